"""ament_python package `bha_ros`: nodes, model, CAN codec, bags and the `bha` command."""
import xml.etree.ElementTree as ElementTree
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "bha_ros"
# package.xml is what ROS reads: the version is written there only (bha_ros.__version__
# reads the installed metadata this produces; test/test_version.py checks the three agree).
VERSION = ElementTree.parse(Path(__file__).resolve().parent / "package.xml").findtext("version")

# ROS executables: `ros2 run bha_ros <name>` finds them in lib/bha_ros (see setup.cfg).
NODE_EXECUTABLES = [
    f"{name} = {PACKAGE}.nodes.{name}:main"
    for name in ("simulator", "pressure_command", "controller", "recorder", "estimator", "viewer",
                 "robotino_bridge")
] + [f"gateway_watchdog = {PACKAGE}.gateway_watchdog:main"]  # not a ROS node: the dead man's switch

setup(
    name=PACKAGE,
    version=VERSION,
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/rviz", glob("rviz/*.rviz")),
        (f"share/{PACKAGE}/foxglove", glob("foxglove/*.json")),
        (f"share/{PACKAGE}/rosdep", glob("rosdep/*.yaml")),
    ],
    install_requires=["setuptools"],
    # `bha identify --dask ADDRESS`: model evaluations on a Dask distributed cluster.
    extras_require={"dask": ["dask==2026.8.0", "distributed==2026.8.0"]},
    zip_safe=True,
    maintainer="bha_ros developers",
    maintainer_email="bha-ros@example.org",
    description="Simulator, pressure gateway, controller and bag tools for the Festo BHA trunk.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": ["bha = bha_ros.cli:main"] + NODE_EXECUTABLES,
    },
)
