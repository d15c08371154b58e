# Topic names of a Clearpath ROS 2 Jazzy robot (Jackal J100, Husky A200), relative to its namespace.
# Use with the robot's namespace:
#   ganav-ros launch --robot jackal --namespace j100_0001 --params params/clearpath.yaml
#   ros2 launch ganav_ros ganav.launch.py robot:=jackal namespace:=j100_0001 params_file:=<share>/params/clearpath.yaml
# Names from Clearpath's ROS 2 Sensors API and Platform API pages (docs.clearpathrobotics.com, ROS 2 Jazzy):
# sensors/camera_<i>/color/image, sensors/lidar3d_<i>/points, platform/odom/filtered (the EKF; platform/odom
# is the wheel odometry alone). cmd_vel stays `cmd_vel`: twist_mux takes it as geometry_msgs/TwistStamped
# (the robot profile's `command:` section) and drives the base.
/**/segmentation_node:
  ros__parameters:
    image_topic: sensors/camera_0/color/image

/**/costmap_node:
  ros__parameters:
    camera_info_topic: sensors/camera_0/color/camera_info
    points_topic: sensors/lidar3d_0/points
    odom_topic: platform/odom/filtered

/**/planner_node:
  ros__parameters:
    odom_topic: platform/odom/filtered
