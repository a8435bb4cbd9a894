"""Checking a node's params files and `-p` overrides before rcl sees them (pure, no rclpy)."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from bha_ros.errors import BhaError
from bha_ros.nodes.ros_args import parse_override, parse_ros_args, read_params_file

ROOT = Path(__file__).resolve().parents[1]


def write(tmp_path: Path, text: str | bytes, name: str = "p.yaml") -> Path:
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return path


@pytest.mark.parametrize("text,message", [
    ("max_pressure:=", "-p max_pressure:=: no value after ':='"),
    (":=1", "-p :=1: no parameter name before ':='"),
    ("max_pressure=1", "no ':=' in it"),
    ("max pressure:=1", "'max pressure' is not a parameter name"),
    ("max_pressure:=[1", "the value is not valid YAML"),
])
def test_malformed_override_is_refused_with_the_argument(text, message):
    with pytest.raises(BhaError, match=re.escape(message)):
        parse_override(text)


def test_override_with_a_node_prefix_applies_only_to_that_node():
    # As in rcl, a node name without a leading / is one in the root namespace.
    sources = parse_ros_args(["x", "--ros-args", "-p", "simulator:dt:=0.001", "-p", "rate:=5.0"])
    assert sources.origin("/simulator", "dt") == "-p simulator:dt:=0.001"
    assert sources.origin("/bha/simulator", "dt") is None
    assert sources.origin("/bha/controller", "rate") == "-p rate:=5.0"


@pytest.mark.parametrize("content,message", [
    (b"\xff\xfe/**:\n", r"not UTF-8 text \(byte 0xff on line 1\)"),
    ("/**:\n  ros__parameters:\n    a: [1\n", "invalid YAML at line 4, column 1"),
    ("", r"not a ROS params file \(empty\)"),
    ("- 1\n- 2\n", r"not a ROS params file \(not a mapping\)"),
    ("/**:\n  max_pressure: 1.0\n",
     "not a ROS params file: key 'max_pressure' under '/\\*\\*' holds 1.0 outside ros__parameters"),
    ("ros__parameters:\n  a: 1\n", "ros__parameters must be under a node name"),
    ("/**:\n  ros__parameters: 3\n", r"ros__parameters under '/\*\*' must be a mapping"),
])
def test_broken_params_file_is_one_line_naming_the_file(tmp_path, content, message):
    path = write(tmp_path, content)
    with pytest.raises(BhaError, match=f"^params file {path}: {message}") as info:
        parse_ros_args(["node", "--ros-args", "--params-file", str(path)])
    assert "\n" not in str(info.value)


def test_a_model_config_given_as_params_file_is_not_a_params_file():
    with pytest.raises(BhaError, match="arm.yaml: not a ROS params file: key 'model' holds 'full'"):
        read_params_file(ROOT / "config" / "arm.yaml")


def test_missing_params_file(tmp_path):
    with pytest.raises(BhaError, match=f"^params file {tmp_path}/nope.yaml: no such file$"):
        parse_ros_args(["--ros-args", "--params-file", str(tmp_path / "nope.yaml")])


def test_option_without_its_value():
    with pytest.raises(BhaError, match="--params-file needs a value"):
        parse_ros_args(["--ros-args", "--params-file"])


def test_every_installed_params_file_reads():
    for path in sorted((ROOT / "config").glob("*.yaml")):
        text = path.read_text()
        if "ros__parameters" in text:
            assert read_params_file(path).nodes["/**"], path


def test_nested_namespaces_and_parameters_are_flattened(tmp_path):
    path = write(tmp_path, "bha:\n  simulator:\n    ros__parameters:\n      valve: {rate: 2.0}\n      dt: 0.001\n"
                           "/**:\n  ros__parameters:\n    use_sim_time: true\n")
    assert read_params_file(path).nodes == {"/bha/simulator": {"valve.rate": 2.0, "dt": 0.001},
                                            "/**": {"use_sim_time": True}}


def test_origin_follows_rcl_precedence_and_node_patterns(tmp_path):
    first = write(tmp_path, "/**:\n  ros__parameters:\n    a: 1\n    b: 1\n", "first.yaml")
    second = write(tmp_path, "/bha/*:\n  ros__parameters:\n    a: 2\n/other/x:\n  ros__parameters:\n    b: 2\n",
                   "second.yaml")
    sources = parse_ros_args(["n", "--ros-args", "--params-file", str(first), "--params-file", str(second),
                              "-r", "-p:=ignored", "--", "-p", "c:=3", "--ros-args", "-p", "c:=4"])
    assert sources.origin("/bha/x", "a") == f"params file {second}"       # the later file wins
    assert sources.origin("/bha/x", "b") == f"params file {first}"        # /other/x is not this node
    assert sources.origin("/bha/deep/x", "a") == f"params file {first}"   # * is one level only
    assert sources.origin("/bha/x", "c") == "-p c:=4"                     # outside --ros-args ignored
    assert sources.origin("/bha/x", "d") is None
