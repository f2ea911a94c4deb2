from setuptools import find_packages, setup

package_name = "uvms_sim"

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
        "Simulator node: integrates the true UVMS plant with contact and sea current, publishes "
        "sim time, states, a noisy F/T wrench and the contact ground truth. Knows no controller."
    ),
    license="Apache-2.0",
    entry_points={"console_scripts": ["simulator = uvms_sim.simulator_node:main"]},
)
