"""Launch the golf swing graph on a real ROS 2 Jazzy install.

    ros2 launch golf_tracking golf_pipeline.launch.py                       # live camera topics
    ros2 launch golf_tracking golf_pipeline.launch.py bag:=bags/face_on_driver record:=out/run1

With ``bag`` set, bag_player replays it with lossless offline QoS and pacing (every node that takes it
gets ``offline:=true``); with ``record`` set, bag_recorder writes every output topic there. The nodes,
their per-frame topics and the player's lead are those of golf_tracking.graph, as for
``golf-swing track``.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node

from golf_tracking.graph import GRAPH_NODES, PLAYER, RECORDER, max_lead, node_parameters, pace_topics


def generate_launch_description() -> LaunchDescription:
    bag = LaunchConfiguration("bag")
    record = LaunchConfiguration("record")
    offline = PythonExpression(["'true' if '", bag, "' else 'false'"])
    args = [
        DeclareLaunchArgument("bag", default_value="", description="bag to replay (empty = live)"),
        DeclareLaunchArgument("record", default_value="", description="bag to record outputs to"),
        DeclareLaunchArgument("rate", default_value="0.0",
                              description="replay speed, x real time (0 = as fast as the graph)"),
    ]
    nodes = [
        Node(package="golf_tracking", executable=row.executable, name=row.executable, output="screen",
             parameters=[node_parameters(row, offline)])
        for row in GRAPH_NODES
    ]
    player = Node(
        package="golf_tracking", executable=PLAYER, name=PLAYER, output="screen",
        condition=IfCondition(PythonExpression(["'", bag, "' != ''"])),
        parameters=[{"bag": bag, "rate": LaunchConfiguration("rate"), "offline": True,
                     "pace_topics": pace_topics(), "max_lead": max_lead(),
                     "wait_subscribers": 1, "wait_timeout": 120.0}],
    )
    recorder = Node(
        package="golf_tracking", executable=RECORDER, name=RECORDER, output="screen",
        condition=IfCondition(PythonExpression(["'", record, "' != ''"])),
        parameters=[{"output": record, "offline": offline}],
    )
    return LaunchDescription([*args, recorder, *nodes, player])
