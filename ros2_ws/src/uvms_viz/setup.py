from setuptools import find_packages, setup

package_name = "uvms_viz"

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
        "Scene publisher: robot description, transforms (as robot_state_publisher) and task markers "
        "of a UVMS run, for RViz and Foxglove. Knows no controller."
    ),
    license="Apache-2.0",
    entry_points={"console_scripts": ["scene_publisher = uvms_viz.scene_publisher_node:main"]},
)
