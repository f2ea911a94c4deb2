from setuptools import find_packages, setup

package_name = "uvms_cbf_control"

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
        "CBF controller core (kinematic and dynamic layers, OSQP torque QP) and its "
        "kinematic_cbf / dynamic_cbf nodes."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "kinematic_cbf = uvms_cbf_control.kinematic_cbf_node:main",
            "dynamic_cbf = uvms_cbf_control.dynamic_cbf_node:main",
        ]
    },
)
