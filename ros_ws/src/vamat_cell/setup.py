from glob import glob

from setuptools import find_packages, setup

PACKAGE = "vamat_cell"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.xml")),
    ],
    package_data={PACKAGE: ["data/*"]},
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="vamat maintainers",
    maintainer_email="maintainers@vamat.dev",
    description="The vamat cell: launcher, orchestrator, recorder and bag player.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "recorder = vamat_cell.recorder_node:main",
            "orchestrator = vamat_cell.orchestrator_node:main",
            "bag_player = vamat_cell.bag_player_node:main",
        ],
    },
)
