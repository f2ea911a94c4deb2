from setuptools import find_packages, setup

package_name = "uvms_campaign"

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
        "Randomized paired safety campaigns of headless runs: spec, sampler, task, local / Dask runner, "
        "SQLite store, report; and the physical current limit tool."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "campaign = uvms_campaign.cli:main",
            "physical_limit = uvms_campaign.physical_limit_cli:main",
        ]
    },
)
