from glob import glob

from setuptools import find_packages, setup

PACKAGE = "vamat_classify"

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
    description="Material classifiers, training, evaluation and fusion of vamat.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "vision_classifier = vamat_classify.classifier_node:main_vision",
            "touch_classifier = vamat_classify.classifier_node:main_touch",
            "audio_classifier = vamat_classify.classifier_node:main_audio",
            "fusion = vamat_classify.fusion_node:main",
        ],
    },
)
