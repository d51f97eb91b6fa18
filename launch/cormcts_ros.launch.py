"""Launch the planner node (and, optionally, the fake perception) on a real ROS 2 install.

    ros2 launch cormcts_ros cormcts_ros.launch.py
    ros2 launch cormcts_ros cormcts_ros.launch.py profile:=paper fake_perception:=false
    ros2 launch cormcts_ros cormcts_ros.launch.py params_file:=/path/to/planner.yaml

``profile`` picks config/planner.yaml (vehicle, default: the node's defaults) or
config/planner_paper.yaml (the paper's settings);
``params_file`` overrides it. With ``fake_perception:=true`` (default) both nodes run the
``scenario`` (default lane_end); without it the planner's road comes from ``params_file``
(a profile carries none: the planner reports "no road" until it is given one). Needs the
``launch`` and ``launch_ros`` packages (apt), which
are not on PyPI: the pip-only setup of this repository cannot run this file.
"""

from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from launch import LaunchDescription


def generate_launch_description() -> LaunchDescription:
    config_dir = PathJoinSubstitution([FindPackageShare("cormcts_ros"), "config"])
    profile_file = PythonExpression(
        [
            "'planner_paper.yaml' if '",
            LaunchConfiguration("profile"),
            "' == 'paper' else 'planner.yaml'",
        ]
    )
    default_params = PathJoinSubstitution([config_dir, profile_file])
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "profile", default_value="vehicle", description="vehicle (default) or paper"
            ),
            DeclareLaunchArgument(
                "params_file",
                default_value=default_params,
                description="planner parameters file (overrides profile)",
            ),
            DeclareLaunchArgument(
                "fake_perception",
                default_value="true",
                description="also start the fake perception (lane_end scenario)",
            ),
            DeclareLaunchArgument(
                "scenario",
                default_value="lane_end",
                description="scenario of both nodes when fake_perception is true",
            ),
            Node(  # with the fake perception: both on the same scenario
                package="cormcts_ros",
                executable="planner_node",
                name="cormcts_planner",
                output="screen",
                parameters=[
                    LaunchConfiguration("params_file"),
                    {"scenario": LaunchConfiguration("scenario")},
                ],
                condition=IfCondition(LaunchConfiguration("fake_perception")),
            ),
            Node(  # in a vehicle stack: the road from the params file
                package="cormcts_ros",
                executable="planner_node",
                name="cormcts_planner",
                output="screen",
                parameters=[LaunchConfiguration("params_file")],
                condition=UnlessCondition(LaunchConfiguration("fake_perception")),
            ),
            Node(
                package="cormcts_ros",
                executable="fake_perception",
                name="fake_perception",
                output="screen",
                parameters=[
                    PathJoinSubstitution([config_dir, "fake_perception.yaml"]),
                    {"scenario": LaunchConfiguration("scenario")},
                ],
                condition=IfCondition(LaunchConfiguration("fake_perception")),
            ),
        ]
    )
