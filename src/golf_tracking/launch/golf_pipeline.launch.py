"""Launch the golf swing graph on a real ROS 2 Jazzy install.

    ros2 launch golf_tracking golf_pipeline.launch.py                       # live camera topics
    ros2 launch golf_tracking golf_pipeline.launch.py bag:=bags/face_on_driver record:=out/run1

With ``bag`` set, bag_player replays it with lossless offline QoS and pacing (every node gets
``offline:=true``); with ``record`` set, bag_recorder writes every output topic there. The graph nodes
are the same as golf_tracking.graph.GRAPH_NODES (kept in sync by test/test_launch.py).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node

# (executable, per-frame topic) in data-flow order.
GRAPH = [
    ("foreground_masking", "/golf/foreground_mask"),
    ("club_tracker", "/golf/club"),
    ("joint_tracker", "/golf/joints_2d"),
    ("motion_optimizer", "/golf/joint_states"),
    ("swing_metrics", "/golf/swing_metrics"),
]
# Images the player may run ahead of the slowest node: above every node's delay_frames + 1, as
# golf_tracking.pipeline chooses it (checked by test/test_launch.py).
MAX_LEAD = 5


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
        Node(package="golf_tracking", executable=exe, name=exe, output="screen",
             parameters=[{"offline": offline}])
        for exe, _ in GRAPH
    ]
    player = Node(
        package="golf_tracking", executable="bag_player", name="bag_player", output="screen",
        condition=IfCondition(PythonExpression(["'", bag, "' != ''"])),
        parameters=[{"bag": bag, "rate": LaunchConfiguration("rate"), "offline": True,
                     "pace_topics": [t for _, t in GRAPH], "max_lead": MAX_LEAD,
                     "wait_subscribers": 1, "wait_timeout": 120.0}],
    )
    recorder = Node(
        package="golf_tracking", executable="bag_recorder", name="bag_recorder", output="screen",
        condition=IfCondition(PythonExpression(["'", record, "' != ''"])),
        parameters=[{"output": record, "offline": offline}],
    )
    return LaunchDescription([*args, recorder, *nodes, player])
