import glob

from setuptools import find_packages, setup

package_name = "uvms_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", glob.glob("launch/*.launch.py")),  # full installs: ros2 launch
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="UVMS CBF developers",
    maintainer_email="uvms-dev@example.com",
    description=(
        "The UVMS node graph: its runners (run_graph, composed, the launch file), the MCAP "
        "recorder, the Foxglove bridge and bag replay into a live graph."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "recorder = uvms_bringup.recorder_node:main",
            "run_graph = uvms_bringup.run_graph:main",
            "composed = uvms_bringup.composed:main",
            "replay = uvms_bringup.replay:main",
            "foxglove_bridge = uvms_bringup.foxglove_bridge:main",
        ]
    },
)
