"""ros2 launch ganav_ros ganav.launch.py [robot:=jackal] [sim:=walkway] [seed:=1]

The same stack as `ganav-ros launch`, for colcon installs with a full ROS 2: segmentation, costmap and
planner nodes, plus sim_node when `sim` names a scenario (everything then on simulated time).
Remember ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST if the robot's DDS must stay on the host.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

NODES = ("segmentation_node", "costmap_node", "planner_node")


def _nodes(context):
    share = get_package_share_directory("ganav_ros")
    robot = LaunchConfiguration("robot").perform(context)
    sim = LaunchConfiguration("sim").perform(context)
    seed = int(LaunchConfiguration("seed").perform(context))
    sim_time = bool(sim)
    actions = []
    for name in NODES + (("sim_node",) if sim else ()):
        params_file = os.path.join(share, "params", name.replace("_node", "") + ".yaml")
        params = [params_file] if os.path.isfile(params_file) else []
        extra = {"use_sim_time": sim_time}
        if name != "segmentation_node":
            extra["robot"] = robot
        if name == "sim_node":
            extra.update(scenario=sim, seed=seed)
        actions.append(Node(package="ganav_ros", executable=name, name=name, output="screen",
                            parameters=params + [extra]))
    return actions


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("robot", default_value="jackal", description="jackal or husky"),
        DeclareLaunchArgument("sim", default_value="", description="scenario for sim_node ('' = real robot)"),
        DeclareLaunchArgument("seed", default_value="1", description="world seed for sim_node"),
        OpaqueFunction(function=_nodes),
    ])
