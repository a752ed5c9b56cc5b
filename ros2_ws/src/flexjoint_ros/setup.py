from setuptools import find_packages, setup

package_name = "flexjoint_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy"],
    zip_safe=False,
    maintainer="flexjoint developers",
    maintainer_email="flexjoint@example.com",
    description="ROS 2 glue shared by the flexjoint nodes.",
    license="Apache-2.0",
)
