# costmap_node (ganav_ros.costmap_node): ROS parameter file. The `costmap.*` keys are the core's
# CostmapConfig (ganav_core/costmap/config.py); group costs and slope/step/roughness limits come
# from the robot file's `costmap:` section (params/robots/<robot>.yaml).
/**/costmap_node:
  ros__parameters:
    costmap:
      robot: jackal                # params/robots/<robot>.yaml: mounts, footprint, terrain costs
      resolution: 0.1              # m per cell
      size: 20.0                   # m; square window centred on the robot, in `frame`
      frame: odom
      # mask group id -> group name: the segmentation checkpoint's grouping order (rugd_6 here)
      group_names: [background, smooth, rough, bumpy, forbidden, obstacle]
      projection: flat             # flat (the paper's ground homography) or elevation (LiDAR surface)
      max_range: 10.0              # m; mask pixels whose ground lies further are never projected
      min_depth: 0.2               # m along the optical axis
      point_min_range: 0.4         # m from the LiDAR
      point_max_range: 20.0
      self_filter_margin: 0.1      # m round the footprint: returns off the robot itself are dropped
      neighbourhood: 1             # cells: plane-fit and step radius
      obstacle_radius: 0.9         # m: obstacles up to twice as wide are lethal over their footprint
      bump_radius: 0.4             # m: below the step limit, only bumps up to twice as wide cost their height
      height_noise: 0.02           # m: height ranges within one cell up to this are LiDAR noise
      decay_time: 30.0             # s; cells not seen for longer are dropped (0 keeps them)
      # decay_keep_radius: 2.4     # m round the robot where cells never decay nor are cleared (unset: the
      #                            # LiDAR's blind radius + the footprint's circumscribed radius; 0 turns it off)
      surface_fill_radius: 1.0     # m; elevation projection only
      occlusion_tolerance_px: 1.0  # elevation projection only
      # unseen_in_view_cost: 50    # cost for cells in view showing no ground group (unset: left as they are)
      unprojected_groups: [obstacle]  # flat projection: above-ground groups, left to the LiDAR layer
    groups_topic: ganav/groups
    camera_info_topic: camera/camera_info   # "" to use the robot profile's camera
    camera_info_matrix: K          # K (with the lens in distortion_model / D) or P (a rectified image, no lens)
    points_topic: lidar/points
    odom_topic: odom
    costmap_topic: ganav/costmap
    clear_topic: ganav/clear_costmap   # std_msgs/Float32 r: forget what lies beyond r m (planner recovery)
    publish_layers: false          # also /ganav/semantic_cost and /ganav/elevation_cost
    semantic_topic: ganav/semantic_cost
    elevation_topic: ganav/elevation_cost
    publish_rate: 5.0              # Hz timer: publishes what LiDAR scans added (a new mask goes out at once)
    max_publish_rate: 15.0         # Hz cap on all publishing (and at most half the time spent publishing)
    queue_depth: 5
    pose_buffer: 2.0               # s of odometry kept for stamp association
    max_pose_gap: 0.1              # s; a mask or scan further from every pose is dropped
    clock_skew_limit: 5.0          # s; a stamp this far from every odometry stamp is reported as another clock
    jump_tolerance: 0.5            # m beyond the robot's top speed before odometry counts as a jump
    mounts_from_tf: false          # true: camera and LiDAR mounts from TF at start (needs tf2_ros), else the profile's
    tf_timeout: 3.0                # s to wait for those transforms before keeping the profile's mounts
    diagnostics_rate: 1.0
    stats_window: 200              # last N samples behind each /diagnostics latency and rate
    stale_after: 2.0               # s without input -> STALE on /diagnostics
