from glob import glob

from setuptools import find_packages, setup

package_name = "uvms_scenario"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/scenarios", glob("scenarios/*.yaml")),
        # the default scenario's robot description (committed; tests/test_robot_description.py keeps it
        # equal to uvms_scenario.robot_description's output)
        ("share/" + package_name + "/urdf", ["urdf/uvms.urdf"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="UVMS CBF developers",
    maintainer_email="uvms-dev@example.com",
    description=(
        "Scenario files, their schema and validation, the typed immutable Scenario, the task "
        "(plane, errors, references) and the assembly of a run (models, initial state, plant, F/T sensor)."
    ),
    license="Apache-2.0",
    entry_points={"console_scripts": []},
)
