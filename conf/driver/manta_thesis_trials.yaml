# The Manta thesis's trials (thesis sections 3.1-3.1.2, Table 3): the rover starts at a random pose
# and heading, the goal lies goal_distance_m straight ahead along the start heading, and a
# trial ends when the rover enters the area of interest (reached), when time_limit_s passes
# (timeout), or earlier when it is stuck or capsized. One segment per trial; the rover is
# placed anew for each trial. A recording of trials_per_recording trials needs a duration_s of at
# least trials_per_recording * (settle_s + time_limit_s).
type: manta_thesis_trials
trials_per_recording: 20
goal_distance_m: 3.0         # Table 3: DIST_TO_GOAL
goal_radius_m: 0.2           # Table 3: AREA_OF_INTEREST (radius)
time_limit_s: 10.0           # Table 3: MAX_SIM_TIME 10'000 ms
speed_m_s: 1.0               # Table 3: MOTOR_VEL 1.0, read as 1 m/s (docs/simulation.md)
heading_gain: 2.0            # yaw rate per radian of heading error, capped by the steering limit
settle_s: 0.5                # at rest after placement, before the trial's clock starts
stuck_window_s: 3.0          # stuck: less than stuck_min_progress_m over stuck_window_s
stuck_min_progress_m: 0.05
capsize_deg: 60.0            # capsized: tilt (roll/pitch) beyond this
# Start constraints (the thesis: "a random position"): the footprint's half diagonal
# (0.56 m for the Manta) from the map edge and rigid obstacles, any slope.
clearance_m: 0.6
max_start_slope_deg: 90.0
start_draws: 200             # random poses tried for a start whose goal is on the map
edge_margin_m: 0.6           # start and goal this far inside the map; leaving it ends a trial (unknown)
