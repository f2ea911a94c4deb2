from setuptools import find_packages, setup

package_name = "uvms_ros_common"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="UVMS CBF developers",
    maintainer_email="uvms-dev@example.com",
    description=(
        "Shared ROS 2 plumbing of the UVMS nodes: parameter schema (declare once, validate, "
        "generate --help), node runtime, topic table, message conversions and input validation."
    ),
    license="Apache-2.0",
    entry_points={"console_scripts": []},
)
