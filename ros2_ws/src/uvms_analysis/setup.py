from setuptools import find_packages, setup

package_name = "uvms_analysis"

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
        "The analysis of one run, without ROS: bag reading, the run's arrays (RunArrays, shared with the "
        "headless loop), its metrics, THE safety verdict, figures, comparison of two runs, offline "
        "regression of the controller core."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "analyze = uvms_analysis.analyze:main",
            "compare = uvms_analysis.compare:main",
            "regress = uvms_analysis.regress:main",
        ]
    },
)
