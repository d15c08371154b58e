"""ros2 launch ganav_ros ganav.launch.py [robot:=jackal] [namespace:=robot1] [sim:=walkway] [seed:=1]
    [use_sim_time:=true|false] [params_file:=/path/a.yaml,/path/b.yaml] [composed:=true|false]

The same stack as `ganav-ros launch`, for colcon installs with a full ROS 2: segmentation, costmap
and planner nodes, plus sim_node when `sim` names a scenario. Both read `ganav_ros.stack`, which
decides the nodes, their parameter files (share/ganav_ros/params/<node>.yaml, then `params_file`)
and parameters (the robot reaches each node under its own parameter name). $GANAV_PARAMS, where
set, replaces share/ganav_ros/params, as it does for the nodes.

Arguments:
  robot         a profile in params/robots (jackal, husky) or a robot file path
  namespace     namespace for every node ('' = none); topics are relative, so it moves the stack
  sim           walkway, trail, dirt_road or off_road: also run sim_node ('' = a real robot)
  seed          world seed for sim
  use_sim_time  true or false; '' (the default) = true exactly when sim is set
  params_file   extra parameter files for every node, COMMA-separated (a path may hold spaces but no
                comma), applied in the order given after the shipped ones; a later file wins
  composed      true: segmentation, costmap and planner nodes in one process (executable ganav_stack,
                the same node names, topics and parameters): less memory than three processes, the
                same latency (docs/robot.md); false (the default): one process each
A bad argument (unknown robot or scenario, missing file) stops the launch with one line naming it.
DDS is the environment's, as for `ganav-ros launch`: nothing set is changed; where discovery stays
on this computer (ROS_AUTOMATIC_DISCOVERY_RANGE unset or LOCALHOST) and no profile is set, the nodes
get FASTRTPS_DEFAULT_PROFILES_FILE=<share>/params/dds/fastdds_large_frames.xml (large frames over
shared memory; give it to the camera driver too: docs/robot.md).
"""
import os
import tempfile

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from ganav_ros.dds import user_environment
from ganav_ros.stack import LAUNCH_ARGUMENTS, ComposedDescription, launch_processes
from launch import LaunchDescription


def _nodes(context):
    values = {name: LaunchConfiguration(name).perform(context) for name, _, _ in LAUNCH_ARGUMENTS}
    # The nodes read robot files from the same folder the arguments were checked against.
    params = os.environ.get("GANAV_PARAMS") or os.path.join(get_package_share_directory("ganav_ros"), "params")
    dds, _ = user_environment(os.environ, default_profile=True,
                              profile_file=os.path.join(params, "dds", "fastdds_large_frames.xml"))
    env = {"GANAV_PARAMS": params, **dds}
    actions = []
    for node in launch_processes(values, tempfile.mkdtemp(prefix="ganav_launch_"), params_dir=params):
        files = [str(path) for path in node.params_files]
        if isinstance(node, ComposedDescription):  # no name: it would rename all three nodes
            actions.append(Node(package="ganav_ros", executable=node.executable, namespace=node.namespace or None,
                                output="screen", arguments=["--node-params", str(node.node_params_file)],
                                parameters=files, additional_env=env))
        else:
            actions.append(Node(package="ganav_ros", executable=node.executable, name=node.name,
                                namespace=node.namespace or None, output="screen",
                                parameters=[*files, dict(node.params)], additional_env=env))
    return actions


def generate_launch_description():
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=description)
          for name, default, description in LAUNCH_ARGUMENTS),
        OpaqueFunction(function=_nodes),
    ])
