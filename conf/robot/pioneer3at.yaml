# Adept MobileRobots Pioneer 3-AT: the skid-steer rover of Chavez-Garcia et al. 2018 (the Manta thesis's successor).
# Dimensions from the P3-AT datasheet (508 x 497 x 277 mm body, 21.5 cm wheels, 12 kg).
name: pioneer3at
mass_kg: 12.0
wheel_radius_m: 0.1075
wheel_width_m: 0.09
wheel_mass_kg: 0.6
track_m: 0.40            # lateral distance between left and right wheel centres
wheelbase_m: 0.268       # longitudinal distance between front and rear axles
footprint_m: [0.508, 0.497]   # overall length, width
body_size_m: [0.44, 0.30, 0.16]   # chassis box (length, width, height); bumpers reach 0.254 m ahead of centre
ground_clearance_m: 0.08
max_speed_m_s: 0.7
max_wheel_torque_nm: 3.0
wheel_velocity_gain: 20.0      # N m per rad/s of wheel speed error (motor + speed controller)
wheel_shape: sphere           # sphere | cylinder | ellipsoid (spheres give the smoothest contact on a height field)
friction_cone: pyramidal
tyre:
  solref: [0.02, 1.0]          # contact time constant (s) and damping ratio: pneumatic tyre compliance
  # Impedance from 0.01 at first touch to 0.95 at 3 mm of deflection: a tyre's contact patch
  # grows from a point as it deflects. A contact that is nearly rigid from first touch
  # ([0.9, 0.95, 0.002]) makes MuJoCo lift a sliding wheel off the ground: skid-steer turning
  # then hops the wheels (std of az ~4 m/s^2 turning in place on road, docs/simulation.md).
  solimp: [0.01, 0.95, 0.003]
  friction_torsional: 0.01
  friction_rolling: 0.001
bumper:
  size_m: [0.034, 0.44, 0.10]  # front bumper box (depth, width, height), 1.3 cm ahead of the front tyres
  height_m: 0.16               # bumper centre above ground
  force_threshold_n: 1.0       # contact reported when the normal force exceeds this

sensors:
  imu:
    rate_hz: 200.0
    T_base_imu:
      translation: [0.0, 0.0, 0.20]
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
    track_scale: 1.5                # skid-steer: effective track = track_m * track_scale (wheel slip when turning; in place on road the rover yaws at 0.66 of the command; docs/simulation.md, "Turning and vibration")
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
      translation: [0.18, 0.0, 0.55]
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
