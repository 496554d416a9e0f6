from glob import glob

from setuptools import find_packages, setup

PACKAGE = "vamat_sensors"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
    ],
    package_data={PACKAGE: ["data/*"]},
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="vamat maintainers",
    maintainer_email="maintainers@vamat.dev",
    description="The simulated sensing world of vamat.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "scene = vamat_sensors.scene_node:main",
            "camera = vamat_sensors.camera_node:main",
            "tactile = vamat_sensors.tactile_node:main",
            "impact_audio = vamat_sensors.impact_audio_node:main",
            "object_set_info = vamat_sensors.object_set_info:main",
        ],
    },
)
