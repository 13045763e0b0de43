from setuptools import find_packages, setup

PACKAGE = "golf_msgs_py"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="golf_tracking maintainers",
    maintainer_email="maintainers@golf-tracking.invalid",
    description="Wire contract of the golf swing tracking suite",
    license="Apache-2.0",
    tests_require=["pytest"],
)
