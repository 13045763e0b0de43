from glob import glob

from setuptools import find_packages, setup

PACKAGE = "golf_tracking"

# One console_scripts entry per node (what `ros2 run golf_tracking <node>` finds) plus the CLI.
NODES = [
    "bag_player",
    "bag_recorder",
    "foreground_masking",
    "club_tracker",
    "joint_tracker",
    "motion_optimizer",
    "swing_metrics",
]

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["data/*", "data/**/*"]},
    include_package_data=True,
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/urdf", glob("urdf/*.urdf")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="golf_tracking maintainers",
    maintainer_email="maintainers@golf-tracking.invalid",
    description="Monocular 3-D tracking of the golf swing as a ROS 2 node suite",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [f"{n} = {PACKAGE}.nodes.{n}:main" for n in NODES]
        + ["golf-swing = golf_tracking.cli:main"],
    },
)
