"""ament_python package heli_example_controller: a cascaded PD controller for heli_ft_control."""
from setuptools import setup

PACKAGE = "heli_example_controller"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=[PACKAGE],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="heli_ft_control developers",
    maintainer_email="heli-ft-control@example.org",
    description="Example controller for the heli_ft_control testbed: cascaded PD as a ROS 2 node and as a plugin.",
    license="Apache-2.0",
    entry_points={"console_scripts": [f"pd_controller = {PACKAGE}.node:main"]},
)
