from setuptools import find_packages, setup

PACKAGE = "vamat_bag"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="vamat maintainers",
    maintainer_email="maintainers@vamat.dev",
    description="vamat's bags without rclpy: MCAP reader and writer, metadata, repair, merging, datasets.",
    license="Apache-2.0",
)
