# Clearpath Jackal (J100) with a RealSense-like camera (70 degree field of view) and a 16-beam LiDAR.
# Limits and sizes from the ROS 2 platform config (REFERENCE.md section 5). Each section is read by
# one component; add new sections for new components. base_link is on the ground under the centre.
robot:
  name: jackal
  footprint_half_x: 0.254      # m
  footprint_half_y: 0.2159     # m
  max_linear_velocity: 2.0     # m/s
  max_angular_velocity: 4.0    # rad/s
  linear_acceleration: 20.0    # m/s^2
  angular_acceleration: 25.0   # rad/s^2
  track: 0.37559               # m
  wheel_radius: 0.098          # m
  ground_clearance: 0.065      # m

camera:
  width: 640
  height: 480
  horizontal_fov_deg: 70.0
  rate_hz: 10.0

camera_mount:                  # camera body in base_link
  x: 0.15
  y: 0.0
  height: 0.45                 # m above the ground
  pitch_down_deg: 10.0
  yaw_deg: 0.0
  roll_deg: 0.0

lidar:
  beams: 16
  vertical_min_deg: -15.0
  vertical_max_deg: 15.0
  azimuth_step_deg: 0.2
  max_range: 100.0
  min_range: 0.4
  range_noise_std: 0.02
  water_return_probability: 0.1
  rate_hz: 10.0

lidar_mount:                   # lidar frame in base_link
  x: 0.0
  y: 0.0
  z: 0.55
  roll_deg: 0.0
  pitch_deg: 0.0
  yaw_deg: 0.0
