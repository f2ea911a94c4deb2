from setuptools import find_packages, setup

package_name = "uvms_headless"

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
        "The closed loop without DDS (the controller core, the true plant and the F/T sensor stepped as "
        "the node graph steps them), its report (the analysis of uvms_analysis) and the headless and "
        "check_scenario tools."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "headless = uvms_headless.cli:main",
            "check_scenario = uvms_headless.check_scenario:main",
        ]
    },
)
