"""Installed files of the package: config files in share/bha_ros, found through the ament index."""
from __future__ import annotations

from pathlib import Path

from bha_ros.errors import BhaError

PACKAGE = "bha_ros"

# The config file each model kind reads by default.
DEFAULT_CONFIG = {"full": "arm.yaml", "paper": "paper.yaml"}


def model_config_path(model: str, explicit: str) -> Path:
    """`explicit` if given, else share/bha_ros/config/<default for model> of the install."""
    if explicit:
        path = Path(explicit).expanduser()
        if not path.is_file():
            raise BhaError(f"parameter model_config: no such file {str(path)!r}")
        return path
    if model not in DEFAULT_CONFIG:
        raise BhaError(f"parameter model: {model!r} is not allowed; allowed: {', '.join(DEFAULT_CONFIG)}")
    return share_config(DEFAULT_CONFIG[model])


def share_config(name: str) -> Path:
    """share/bha_ros/config/<name> of the installed package."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        share = Path(get_package_share_directory("bha_ros"))
    except PackageNotFoundError:
        raise BhaError("bha_ros is not installed in the ament index: source install/setup.bash "
                       "or set parameter model_config to a file") from None
    path = share / "config" / name
    if not path.is_file():
        raise BhaError(f"installed config file {path} not found (run `make setup`)")
    return path


def share_file(relative: str, package: str = PACKAGE) -> Path:
    """share/<package>/<relative> of the installed package (not checked to exist)."""
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory(package)) / relative
