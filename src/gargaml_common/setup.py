from setuptools import find_packages, setup

package_name = "gargaml_common"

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
    description="What the GARGAML simulator node and learner share (rclpy session, stop signals, conversions).",
    license="MIT",
)
