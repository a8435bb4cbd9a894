"""One version: package.xml's (what ROS reads) is the one setup.py builds, bha_ros.__version__
reports and `bha --version` prints."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from catkin_pkg.package import parse_package

import bha_ros
import bha_ros.cli

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def package_xml_version() -> str:
    version = parse_package(str(ROOT / "package.xml")).version
    assert version, "package.xml has no <version>"
    return version


def test_setup_py_builds_the_package_xml_version(package_xml_version):
    result = subprocess.run([sys.executable, "setup.py", "--version"], cwd=ROOT, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().splitlines()[-1] == package_xml_version


def test_installed_version_is_the_package_xml_version(package_xml_version):
    # Differs after a version change until `make setup` reinstalls the package.
    assert bha_ros.__version__ == package_xml_version


def test_bha_version_prints_it(package_xml_version, capsys):
    with pytest.raises(SystemExit) as exit_info:
        bha_ros.cli.main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == f"bha_ros {package_xml_version}"
