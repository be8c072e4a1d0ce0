"""Starts the dust predictor node with a parameters file, in a namespace of your choice.

    ros2 launch launch/lunar_dust.launch.py [namespace:=/lander_a] \
        [params_file:=config/node_params.yaml] [config:=config/node.yaml] \
        [executable:=lunar-dust]

`lunar-dust` is a plain executable, not an ament package, so the node is started as a process
with ROS arguments in rcl's grammar (`--ros-args -r __ns:=... --params-file ...`), which it
reads as any rclcpp node does. Relative topic names of `config/node.yaml` resolve in the
namespace, so one launch per lander runs them side by side.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.substitutions import LaunchConfiguration


def generate_launch_description():
    args = [
        DeclareLaunchArgument("executable", default_value="lunar-dust",
                              description="the lunar-dust binary (on PATH, or a path)"),
        DeclareLaunchArgument("config", default_value="config/node.yaml",
                              description="the node's configuration (YAML)"),
        DeclareLaunchArgument("params_file", default_value="config/node_params.yaml",
                              description="ROS parameters (ros__parameters) over the configuration"),
        DeclareLaunchArgument("namespace", default_value="/",
                              description="the node's namespace, e.g. /lander_a"),
        DeclareLaunchArgument("node_name", default_value="lunar_dust_predictor",
                              description="the node's name"),
        DeclareLaunchArgument("log_level", default_value="info",
                              description="debug, info, warn, error or fatal"),
    ]
    node = ExecuteProcess(
        cmd=[
            LaunchConfiguration("executable"), "node",
            "--config", LaunchConfiguration("config"),
            "--ros-args",
            "-r", ["__ns:=", LaunchConfiguration("namespace")],
            "-r", ["__node:=", LaunchConfiguration("node_name")],
            "--params-file", LaunchConfiguration("params_file"),
            "--log-level", LaunchConfiguration("log_level"),
        ],
        name="lunar_dust_predictor",
        output="screen",
        sigterm_timeout="10",
    )
    return LaunchDescription(args + [node])
