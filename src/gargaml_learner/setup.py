from setuptools import find_packages, setup

package_name = "gargaml_learner"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={"gargaml_learner.core": ["presets/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="GARGAML developers",
    maintainer_email="gargaml@example.com",
    description="SAC+HER, MTL and GARGAML learners for the Fetch tasks over ROS 2.",
    license="MIT",
    entry_points={
        "console_scripts": [
            "train = gargaml_learner.cli:train_main",
            "gargaml = gargaml_learner.cli:main",
        ],
    },
)
