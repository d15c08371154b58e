# planner_node parameters (ROS parameter-file form): ros2 run ganav_ros planner_node --ros-args --params-file params/planner.yaml
# The planner's tuning (search, dynamic window) comes from the robot file's `planner:` section
# (params/robots/<robot>.yaml); a `planner.<section>.<key>` parameter here overrides that one value, e.g.
#     planner.controller.cruise_speed: 0.4
planner_node:
  ros__parameters:
    robot: jackal                  # or husky, or a robot file path
    global_frame: odom             # costmap, odometry and goals must be in it
    base_frame: base_link          # frame of TwistStamped commands
    costmap_topic: /ganav/costmap
    odom_topic: /odom
    goal_topic: /goal_pose
    path_topic: /ganav/path
    cmd_vel_topic: /cmd_vel
    stamped_cmd_vel: false         # true: geometry_msgs/TwistStamped (Nav2's enable_stamped_cmd_vel)
    control_rate: 10.0             # Hz, /cmd_vel
    replan_rate: 2.0               # Hz, /ganav/path on every replan (at least 1 Hz)
    input_timeout: 0.5             # s: an older costmap or odometry stops the robot
    diagnostics_rate: 1.0          # Hz (and on every state change)
