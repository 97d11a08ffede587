from setuptools import find_packages, setup

package_name = "fetch_sim_node"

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
    maintainer="GARGAML developers",
    maintainer_email="gargaml@example.com",
    description="MuJoCo simulation of the Fetch tasks behind a ROS 2 node.",
    license="MIT",
    entry_points={
        "console_scripts": [
            "sim = fetch_sim_node.node:main",
        ],
    },
)
