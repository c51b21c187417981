# Long exploratory drives: a sequence of goal-seeking segments to random goals in free space.
type: random_goals
goals: 1000                  # the recording's duration_s ends the drive first
goal_distance_m: [3.0, 9.0]  # distance to each new goal
goal_radius_m: 0.3
settle_s: 0.5                # at rest after placement, before the first goal
speed_m_s: 0.4
time_limit_s: 30.0           # per goal: timeout
heading_gain: 2.0            # yaw rate per radian of heading error
max_yaw_rate_rad_s: 1.2
recovery_s: 1.5              # back up for this long after getting stuck
stuck_window_s: 3.0          # stuck: less than stuck_min_progress_m over stuck_window_s
stuck_min_progress_m: 0.05
capsize_deg: 60.0            # capsized: tilt (roll/pitch) beyond this
clearance_m: 1.0             # start pose at least this far from rigid obstacles
edge_margin_m: 0.8
