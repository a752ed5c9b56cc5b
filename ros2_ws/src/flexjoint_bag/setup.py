from setuptools import find_packages, setup

package_name = "flexjoint_bag"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "pyyaml", "mcap", "mcap-ros2-support"],
    zip_safe=False,
    maintainer="flexjoint developers",
    maintainer_email="flexjoint@example.com",
    description=(
        "Bags of flexjoint: a recorder writing rosbag2-compatible MCAP bags without rosbag2, the "
        "writer, a reader, message definitions from the ament index, and ROS domain leases."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "recorder = flexjoint_bag.recorder:main",
        ],
    },
)
