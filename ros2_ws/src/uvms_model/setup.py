from glob import glob

from setuptools import find_packages, setup

package_name = "uvms_model"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["data/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/scenarios", glob("scenarios/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="UVMS CBF developers",
    maintainer_email="uvms-dev@example.com",
    description=(
        "Pure Python UVMS plant model: kinematics, dynamics, hydrodynamics, contact, sea current, thrusters."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [],
    },
)
