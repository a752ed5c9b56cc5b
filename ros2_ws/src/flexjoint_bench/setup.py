from setuptools import find_packages, setup

package_name = "flexjoint_bench"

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
    description=(
        "Benchmarks of flexjoint (make bench): the controller and plant steps in process, growth with "
        "the number of joints, the ROS lockstep loop, 1 kHz real time and the recorder."
    ),
    license="Apache-2.0",
    entry_points={"console_scripts": []},  # run as `python -m flexjoint_bench.bench` (make bench)
)
