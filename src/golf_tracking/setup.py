import sys
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

sys.path.insert(0, str(Path(__file__).resolve().parent))
from golf_tracking.graph import console_scripts  # noqa: E402 - the graph module is standard-library only

PACKAGE = "golf_tracking"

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
        # One per node (what `ros2 run golf_tracking <node>` finds) plus the CLI, from the graph.
        "console_scripts": console_scripts(),
    },
)
