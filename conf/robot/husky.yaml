# Clearpath Husky A200: the robot behind the BorealTC recordings (990 x 670 x 390 mm, 50 kg).
name: husky
mass_kg: 50.0
wheel_radius_m: 0.1651
wheel_width_m: 0.11
wheel_mass_kg: 2.0
track_m: 0.555
wheelbase_m: 0.512
footprint_m: [0.990, 0.670]
body_size_m: [0.80, 0.42, 0.22]
ground_clearance_m: 0.13
max_speed_m_s: 1.0
max_wheel_torque_nm: 25.0
wheel_velocity_gain: 120.0
wheel_shape: sphere           # sphere | cylinder | ellipsoid (spheres give the smoothest contact on a height field)
friction_cone: pyramidal
tyre:
  solref: [0.02, 1.0]
  # Soft onset as pioneer3at.yaml (without it skid-steer turning hops the wheels), over 5 mm of
  # deflection: the Husky's 13-inch pneumatic tyres under 12 kg each. With 3 mm a diagonal pair
  # still left the ground 7-12 % of the time turning in place at 1.2 rad/s (2.7x the straight
  # vibration); with 5 mm 1.5-2.3 % (1.1x). 6 mm lifts none but softens the contact so much
  # that gravel shakes only 2.8x road over the park (5 mm: 3.2x; docs/simulation.md,
  # a one-off script since removed: docs/simulation.md, "Turning and vibration").
  solimp: [0.01, 0.95, 0.005]
  friction_torsional: 0.01
  friction_rolling: 0.001
bumper:
  size_m: [0.04, 0.60, 0.12]
  height_m: 0.24
  force_threshold_n: 2.0

sensors:
  imu:
    rate_hz: 100.0                    # BorealTC's IMU rate
    T_base_imu:
      translation: [0.0, 0.0, 0.30]
      rpy_deg: [0.0, 0.0, 0.0]
    accel_noise_std_m_s2: 0.03
    gyro_noise_std_rad_s: 0.003
    accel_bias_std_m_s2: 0.03
    gyro_bias_std_rad_s: 0.002
    # Drivetrain vibration (trav_nets.sim.drivetrain; docs/simulation.md, "Simulated vs real
    # vibration spectra"): one motor and gearbox per side. BorealTC's lines sit at 36 and 72 Hz
    # per m/s (27 Hz at 0.75 m/s and its double, 54 Hz, folded to 46 Hz), i.e. at 0.474 and
    # 0.948 of the shaft of a 78.71:1 motor (0.5 / 1 would put them at 28.5 and 43 Hz).
    # Broadband fitted so that the smooth strips of world=flat_test at 0.25 m/s keep
    # BorealTC's FLOORING / ICE floor (0.10-0.13 m/s^2 RMS in 30-50 Hz); x, y weights: the
    # real FLOORING ratios of the x and y to the z floor at 0.2-0.3 m/s (0.21, 0.19 vs 0.12).
    drivetrain:
      gear_ratio: 78.71
      orders: [0.474, 0.948]
      amplitudes_m_s2: [0.4, 0.2]       # peak, at the reference wheel speed
      reference_wheel_speed_rad_s: 3.0  # 0.5 m/s
      speed_exponent: 1.5
      broadband_m_s2: 0.13              # RMS per side at the reference wheel speed
      broadband_band_hz: [20.0, 45.0]
      broadband_speed_exponent: 0.5
      axis_weights: [1.7, 1.5, 1.0]
      anti_alias_fraction: 0.45
  wheels:
    rate_hz: 50.0
    ticks_per_rev: 78000
    velocity_noise_std_rad_s: 0.01
  odometry:
    rate_hz: 50.0
    radius_scale_std: 0.01
    track_scale: 2.0                # in place on road the Husky yaws at 0.49 of the command (measured by a one-off script since removed: docs/simulation.md, "Turning and vibration")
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
    T_base_cam:
      translation: [0.35, 0.0, 0.75]
      pitch_down_deg: 20.0
    depth: true
    depth_format: png16_mm
    rgb_format: png
    near_m: 0.05
    far_m: 40.0

topics:
  imu: /imu/data
  odometry: /husky_velocity_controller/odom
  pose: /ground_truth/odom
  wheels: /joint_states
  bumper: /bumper
  cmd: /husky_velocity_controller/cmd_vel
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
wheel_joints: [front_left_wheel, front_right_wheel, rear_left_wheel, rear_right_wheel]
