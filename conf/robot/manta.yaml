# The Manta thesis's robot, the V-REP "Manta with differential" (thesis Figure 9, courtesy of Qi Wang):
# 1 m x 0.5 m x 0.4 m (thesis Figure 6), a car-like vehicle steered by its front wheels,
# maximum steer angle 30 deg and motor velocity 1.0 (thesis Table 3).
# Built as a car (steering: ackermann): front wheels on steering knuckles turned to Ackermann
# angles, rear wheels driven at a differential's speeds, front wheels rolling freely.
# Rover.command caps |omega| at |v| tan(max_steer_deg) / wheelbase_m: the rear axle turns on
# a radius of at least wheelbase / tan(30 deg) = 1.21 m; it cannot turn on the spot
# (docs/simulation.md).
# Not given by the thesis, chosen (documented assumptions): wheel radius 0.125 m, width 0.08 m,
# wheelbase 0.70 m and track 0.42 m (wheels inside the 1 m x 0.5 m footprint), mass 30 kg,
# ground clearance 0.15 m, 10 N m per wheel (climbs ~35 deg if friction allows).
name: manta
mass_kg: 30.0
wheel_radius_m: 0.125
wheel_width_m: 0.08
wheel_mass_kg: 1.0
track_m: 0.42            # lateral distance between left and right wheel centres
wheelbase_m: 0.70        # longitudinal distance between front and rear axles
footprint_m: [1.0, 0.5]  # overall length, width (thesis: 1 m x 0.5 m)
body_size_m: [0.96, 0.5, 0.25]   # chassis box from 0.15 m to 0.40 m above ground (thesis height 0.4 m)
ground_clearance_m: 0.15
max_speed_m_s: 1.0       # thesis Table 3: MOTOR_VEL 1.0
max_steer_deg: 30.0      # thesis Table 3: MAX_STEER_ANGLE (bicycle-model angle; also caps |omega| / |v|)
steering: ackermann      # front-wheel steering, rear-wheel drive (skid: 4 driven wheels, no steering)
steer_gain_nm_per_rad: 200.0   # steering servo stiffness
max_wheel_torque_nm: 10.0
wheel_velocity_gain: 60.0      # N m per rad/s of wheel speed error (motor + speed controller)
wheel_shape: sphere           # sphere | cylinder | ellipsoid (spheres give the smoothest contact on a height field)
friction_cone: pyramidal
tyre:
  solref: [0.02, 1.0]          # contact time constant (s) and damping ratio: pneumatic tyre compliance
  solimp: [0.9, 0.95, 0.002]
  friction_torsional: 0.01
  friction_rolling: 0.001
bumper:
  size_m: [0.04, 0.46, 0.10]   # front bumper box (depth, width, height): the front 4 cm of the 1 m
  height_m: 0.22               # bumper centre above ground
  force_threshold_n: 2.0       # contact reported when the normal force exceeds this

sensors:
  imu:
    rate_hz: 200.0
    T_base_imu:
      translation: [0.0, 0.0, 0.30]
      rpy_deg: [0.0, 0.0, 0.0]
    accel_noise_std_m_s2: 0.02
    gyro_noise_std_rad_s: 0.002
    accel_bias_std_m_s2: 0.02       # constant bias drawn per recording
    gyro_bias_std_rad_s: 0.001
  wheels:
    rate_hz: 50.0
    ticks_per_rev: 5000             # encoder resolution after gearing (quantises positions)
    velocity_noise_std_rad_s: 0.01
  odometry:
    rate_hz: 50.0
    radius_scale_std: 0.01          # systematic error of the effective wheel radius (drift)
    track_scale: 1.0                # steered, not skidding: the wheels roll on their own arcs
    track_scale_std: 0.03
  pose:
    rate_hz: 50.0
  bumper:
    rate_hz: 50.0
  cmd:
    rate_hz: 10.0
  camera:
    enabled: true
    rate_hz: 4.0
    width: 320
    height: 240
    fovy_deg: 60.0
    T_base_cam:                      # camera optical centre; pitch down is positive
      translation: [0.40, 0.0, 0.45]
      pitch_down_deg: 25.0
    depth: true
    depth_format: png16_mm
    rgb_format: png
    near_m: 0.05
    far_m: 40.0

# ROS topic names (bag export and import).
topics:
  imu: /imu/data
  odometry: /odom
  pose: /ground_truth/odom
  wheels: /joint_states
  bumper: /bumper
  cmd: /cmd_vel
  rgb: /camera/color/image_raw
  depth: /camera/depth/image_raw
  camera_info: /camera/color/camera_info
  tf_static: /tf_static
  metadata: /trav_nets/recording
frames:
  base: base_link
  odom: odom
  world: map
  camera: camera_color_optical_frame
  imu: imu_link
wheel_joints: [front_left_wheel_joint, front_right_wheel_joint, rear_left_wheel_joint, rear_right_wheel_joint]
