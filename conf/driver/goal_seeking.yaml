# The Manta thesis's controller: one goal at distance d straight ahead, heading correction, time limit.
type: goal_seeking
goals: 1
goal_distance_m: 3.0
goal_radius_m: 0.2
settle_s: 0.5                # at rest after placement, before the first goal
speed_m_s: 0.4
time_limit_s: 10.0
heading_gain: 2.0
max_yaw_rate_rad_s: 0.8
recovery_s: 1.5              # back up for this long after getting stuck (with goals > 1)
stuck_window_s: 3.0
stuck_min_progress_m: 0.05
capsize_deg: 60.0
clearance_m: 1.0
edge_margin_m: 0.6
