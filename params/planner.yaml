# planner_node parameters (ROS parameter-file form): ros2 run ganav_ros planner_node --ros-args --params-file params/planner.yaml
# The planner's tuning (search, dynamic window) comes from the robot file's `planner:` section
# (params/robots/<robot>.yaml); a `planner.<section>.<key>` parameter here overrides that one value, e.g.
#     planner.controller.cruise_speed: 0.4
/**/planner_node:
  ros__parameters:
    robot: jackal                  # or husky, or a robot file path
    global_frame: odom             # costmap, odometry and goals must be in it
    base_frame: ""                 # frame of TwistStamped commands; "" = the robot profile's (base_link)
    costmap_topic: ganav/costmap
    odom_topic: odom
    goal_topic: goal_pose
    cancel_topic: ganav/cancel     # std_msgs/Empty: drop the goal, stop, go idle
    clear_topic: ganav/clear_costmap  # std_msgs/Float32: recovery asks costmap_node to clear beyond r m
    path_topic: ganav/path
    cmd_vel_topic: cmd_vel
    # stamped_cmd_vel: true        # unset = the robot profile's type (Clearpath Jazzy: TwistStamped); true/false
                                   # override (left unset here, not "": a later file could not make it true/false)
    control_rate: 10.0             # Hz: /cmd_vel on new odometry at most this often, and at least this often; also at once on a new costmap
    replan_rate: 2.0               # Hz, /ganav/path on every replan (at least 1 Hz)
    max_replan_rate: 5.0           # Hz cap on the replans a costmap that blocks the current path triggers at once
    input_timeout: 0.5             # s: an older costmap or odometry stops the robot
    idle_zero_commands: 5          # zero commands sent on going idle, then nothing (teleop and twist_mux work)
    diagnostics_rate: 1.0          # Hz (and on every state change)
    stats_window: 200              # last N samples behind each /diagnostics latency and rate
