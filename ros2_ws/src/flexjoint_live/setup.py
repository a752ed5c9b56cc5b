from setuptools import find_packages, setup

package_name = "flexjoint_live"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "foxglove-sdk"],
    zip_safe=False,
    maintainer="flexjoint developers",
    maintainer_email="flexjoint@example.com",
    description="Foxglove live view of a running demo, its 3D scene, and the same scene for a recorded bag.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "live_node = flexjoint_live.live_node:main",
            "scene_from_bag = flexjoint_live.scene_from_bag:main",
        ],
    },
)
