# Clearpath Jackal (J100) with base_link where Clearpath's description puts it: 0.0655 m above the
# ground (clearpathrobotics/clearpath_common, clearpath_platform_description/urdf/j100/j100.urdf.xacro:
# footprint_vertical_offset -0.0655, the chassis mesh's offset below base_link). The same robot as
# jackal.yaml, whose base_link is on the ground: its limits and planner, costmap and command
# sections, and sensors at the same height above the ground (the mounts' z, in base_link, are
# jackal.yaml's less 0.0655). A RealSense-like camera (70 degree field of view) and a 16-beam LiDAR.
# Limits and sizes from the ROS 2 platform config (clearpath_config), as in jackal.yaml.
robot:
  name: jackal_j100
  footprint_half_x: 0.254      # m
  footprint_half_y: 0.2159     # m
  max_linear_velocity: 2.0     # m/s
  max_angular_velocity: 4.0    # rad/s
  linear_acceleration: 20.0    # m/s^2
  angular_acceleration: 25.0   # rad/s^2
  track: 0.37559               # m
  wheel_radius: 0.098          # m
  ground_clearance: 0.065      # m
  base_frame: base_link
  base_height: 0.0655          # m of base_link above flat ground (j100.urdf.xacro footprint_vertical_offset)

camera:
  width: 640
  height: 480
  horizontal_fov_deg: 70.0
  rate_hz: 10.0

camera_mount:                  # camera body in base_link
  x: 0.15
  y: 0.0
  z: 0.3845                    # m in base_link: 0.45 m above the ground, as in jackal.yaml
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
  z: 0.4845                    # m in base_link: 0.55 m above the ground, as in jackal.yaml
  roll_deg: 0.0
  pitch_deg: 0.0
  yaw_deg: 0.0

command:                       # what the base takes on cmd_vel (the planner's stamped_cmd_vel / base_frame override it)
  # Clearpath's ROS 2 Jazzy bases take geometry_msgs/TwistStamped, in base_link:
  #  - clearpathrobotics/cpr-documentation, docs_versioned_docs/version-ros2jazzy/ros/tutorials/driving.mdx
  #    (docs.clearpathrobotics.com, "Driving a Robot", ROS 2 Jazzy): teleop_twist_keyboard with
  #    `-p stamped:=true`, and `ros2 topic pub /cmd_vel geometry_msgs/msg/TwistStamped ...`;
  #  - clearpathrobotics/clearpath_nav2_demos, config/j100/nav2.yaml: collision_monitor publishes
  #    cmd_vel with enable_stamped_cmd_vel: true and base_frame_id: "base_link".
  type: TwistStamped           # Twist or TwistStamped
  frame_id: base_link

planner:                       # TERP-style planner (ganav_core.planner); ROS parameters planner.* override it
  search:
    cost_weight: 5.0           # step cost = step length x (1 + cost_weight x mean cell cost / 100)
    lethal_cost: 100           # cells at or above are lethal (TERP: 80)
    unknown_cost: 20           # cost of unknown (-1) cells
    # Inflation as Nav2's: blocked within the footprint's inscribed radius (0.216 m) + inflation_margin of a
    # lethal cell; beyond, cost inscribed_cost x exp(-cost_scaling_factor x (d - inscribed)) out to
    # inflation_radius. Between the inscribed and circumscribed (0.333 m) radii the controller's
    # footprint check decides whether the robot fits at its heading.
    inflation_radius: 1.0      # m
    cost_scaling_factor: 3.0   # 1/m (Nav2's default)
    inscribed_cost: 99
    footprint_padding: 0.1     # m round the footprint in every collision check (Nav2's footprint_padding)
    inflation_margin: 0.05     # m added to the inscribed radius (about the footprint check's error)
    footprint_check_distance: 5.0  # m of each path checked with the oriented footprint (0: off)
    footprint_check_passes: 3  # re-searches round spots where it does not fit
    path_bias: 0.0             # > 0: the path being driven costs that share less in the next replan (hysteresis)
    turn_cost: 1.0              # paths setting off outside the cone ahead pay the turn's time as metres driven
    turn_cost_radius: 1.5       # m round the robot where that is priced
    boundary_ray_tolerance: 0.05  # goal beyond the window: the ray's exit cell while within 5 % of the cheapest border cell
    goal_snap_radius: 1.0      # m: a blocked goal moves to the nearest free cell this close
    start_escape_radius: 1.0   # m: a robot inside inflated cells starts from the nearest free cell
    smoothing_iterations: 30
    smoothing_weight: 0.5
    path_spacing: 0.05         # m
  controller:                  # dynamic window approach
    cruise_speed: 0.65         # m/s (TERP: v <= 0.65; Nav2 demo: 0.5)
    max_turn_rate: 1.0         # rad/s (TERP: 0.4; Nav2 demo: 1.9)
    dt: 0.5                    # s: the window is what the accelerations reach in dt (TERP)
    horizon: 1.5               # s rolled out (TERP)
    rollout_step: 0.1          # s between rollout poses
    control_period: 0.1        # s between commands (the node sets it from its control rate)
    linear_samples: 9
    angular_samples: 21
    goal_tolerance: 0.3        # m
    lookahead: 1.0             # m along the path for the heading error
    rotate_in_place_above: 1.0 # rad
    progress_weight: 3.0
    path_distance_weight: 2.0
    heading_weight: 0.5
    terrain_cost_weight: 1.0
    clearance_weight: 0.3
    clearance_cap: 1.0         # m
    speed_weight: 0.5

costmap:                       # terrain costs for this robot (ganav_core.costmap.TerrainCosts)
  group_costs:                 # group name -> 0..100 (100 lethal), -1 unknown
    background: -1
    smooth: 0
    rough: 20
    bumpy: 50
    forbidden: 100
    obstacle: 100
    navigable: 10              # rugd_4's merged ground group
    water: 100                 # rugd_4
  slope_critical_rad: 1.0      # the common traversability recipe's value
  step_critical_m: 0.08        # below the 0.098 m wheel radius: a Jackal cannot climb the recipe's 0.12 m
  # Narrow obstacles stay at the step limit for a Jackal: at its 0.065 m ground clearance the
  # opening also makes ordinary grass bumps lethal (wider than the chassis, which rides over them),
  # which closed the way in 2 of 10 fresh off-road worlds (docs/navigation.md).
  obstacle_height_critical_m: null
  obstacle_hold_fraction: 1.0  # no obstacle hysteresis: held at half the 0.08 m limit, grass bumps near obstacles closed the way
  roughness_critical_m: 0.05
  slope_weight: 0.4
  step_weight: 0.4
  roughness_weight: 0.2
  max_point_height_m: 1.0      # branches higher above the ground cannot touch a Jackal
  overhead_floor_radius: 0.0   # m: each cell's own lowest point (at 1 m bush and trunk points 0.7-0.9 m up were dropped where the ground near them lies lower; 8 / 8 of 10 off-road against 9 / 9)
