"""Robot model and viewer files (no DDS): the URDF's tree is the tf chain, the tip path,
the RViz config and Foxglove layout load, and the launch file's rviz:=true."""
from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from launch_stub import load_launch_file

from bha_ros.frames import ArmFrames, chain_transforms
from bha_ros.model.build import build_model
from bha_ros.robot_model import rest_geometry, urdf
from bha_ros.share import share_file
from bha_ros.tip_path import TipPath
from bha_ros.viewer.topics import channel_specs

ROOT = Path(__file__).resolve().parents[1]


def urdf_tree(text: str) -> tuple[list[str], dict[str, str]]:
    """(link names, child -> parent) of a URDF, after checking it is one well-formed tree."""
    robot = ET.fromstring(text)
    assert robot.tag == "robot" and robot.get("name")
    links = [link.get("name") for link in robot.findall("link")]
    assert len(set(links)) == len(links)
    parent_of = {}
    for joint in robot.findall("joint"):
        parent, child = joint.find("parent").get("link"), joint.find("child").get("link")
        assert parent in links and child in links and child not in parent_of
        parent_of[child] = parent
    assert len([name for name in links if name not in parent_of]) == 1   # one root
    materials = {m.get("name") for m in robot.findall("material")}
    for link in robot.findall("link"):
        for visual in link.findall("visual"):
            (shape,) = list(visual.find("geometry"))
            sizes = [float(v) for k, v in shape.attrib.items() for v in v.split()]
            assert sizes and all(s > 0 for s in sizes), (link.get("name"), shape.attrib)
            assert visual.find("material").get("name") in materials
    return links, parent_of


def test_urdf_links_and_joints_are_the_tf_chain():
    model = build_model("config/arm.yaml")
    rest = model.reset()
    frames = ArmFrames("arm3_")
    geometry = rest_geometry(0.075, rest.plate_poses)
    links, parent_of = urdf_tree(urdf(frames, geometry))
    chain = chain_transforms(frames, rest.plate_poses, rest.plate_poses[-1])
    assert set(links) == set(frames.chain)
    assert parent_of == {t.child: t.parent for t in chain}
    # Section lengths are the rest shape's, about the bellows' 0.1014 m each.
    assert geometry.section_lengths_m == pytest.approx([np.linalg.norm(chain[0].translation_m),
                                                        np.linalg.norm(chain[1].translation_m)])
    assert all(0.08 < length < 0.12 for length in geometry.section_lengths_m)


def test_urdf_with_the_end_effector_has_its_joints_and_the_tf_tree():
    from bha_ros.frames import EndEffectorGeometry, end_effector_transforms
    from bha_ros.robot_model import EndEffectorDrawing
    rest = build_model("config/arm.yaml").reset()
    frames = ArmFrames("bha_")
    geometry = EndEffectorGeometry(gripper_centre_m=(0.0, 0.0, 0.09), finger_length_m=0.04)
    drawing = EndEffectorDrawing(geometry, rotation_limits_rad=(-1.5, 1.5), opening_limits_m=(0.0, 0.07))
    text = urdf(frames, rest_geometry(0.075, rest.plate_poses), end_effector=drawing)
    links, parent_of = urdf_tree(text)
    tf = [*chain_transforms(frames, rest.plate_poses, rest.plate_poses[-1]),
          *end_effector_transforms(frames, geometry, 0.3, 0.02)]
    assert parent_of == {t.child: t.parent for t in tf}
    joints = {j.get("name"): j for j in ET.fromstring(text).findall("joint")}
    rotation = joints["rotation"]
    assert rotation.get("type") == "revolute" and rotation.find("axis").get("xyz") == "0 0 1"
    assert (rotation.find("limit").get("lower"), rotation.find("limit").get("upper")) == ("-1.5", "1.5")
    for side, axis in (("left", "1 0 0"), ("right", "-1 0 0")):
        finger = joints[f"gripper_{side}_finger"]
        assert finger.get("type") == "prismatic" and finger.find("axis").get("xyz") == axis
        assert float(finger.find("limit").get("upper")) == pytest.approx(0.035)   # half the opening
        assert finger.find("child").get("link") == f"bha_gripper_{side}_finger"
    fixed = joints["bha_gripper_joint"]
    assert fixed.get("type") == "fixed" and fixed.find("origin").get("xyz") == "0 0 0.09"


def test_tip_path_keeps_a_thinned_window():
    path = TipPath(duration_s=2.0, min_step_m=1e-3)
    for i in range(100):                       # 0.1 s apart, 0.4 mm apart: every third kept
        path.add(0.1 * i, np.array([0.0004 * i, 0.0, 0.2]))
    pts = path.points()
    assert all(np.linalg.norm(b - a) >= 1e-3 for a, b in zip(pts, pts[1:]))
    assert pts[-1][0] >= 0.0004 * 97 and pts[0][0] >= 0.0004 * (99 - 20) - 1e-12
    for _ in range(50):                         # at rest: no new points
        path.add(12.0, pts[-1])
    assert len(path.points()) <= 1


def test_rviz_config_loads_with_the_displays_it_needs():
    config = yaml.safe_load((ROOT / "rviz" / "bha.rviz").read_text())
    displays = {d["Class"]: d for d in config["Visualization Manager"]["Displays"]}
    assert {"rviz_default_plugins/TF", "rviz_default_plugins/RobotModel",
            "rviz_default_plugins/MarkerArray"} <= set(displays)
    robot = displays["rviz_default_plugins/RobotModel"]
    assert robot["Description Source"] == "Topic"
    assert robot["Description Topic"]["Durability Policy"] == "Transient Local"
    assert share_file("rviz/bha.rviz").is_file() and share_file("foxglove/bha.json").is_file()


def _leaves(node) -> list[str]:
    return [node] if isinstance(node, str) else _leaves(node["first"]) + _leaves(node["second"])


def test_foxglove_layout_loads_and_every_panel_is_placed():
    layout = json.loads((ROOT / "foxglove" / "bha.json").read_text())
    assert sorted(_leaves(layout["layout"])) == sorted(layout["configById"])
    kinds = {panel_id.split("!")[0] for panel_id in layout["configById"]}
    assert kinds == {"3D", "Plot", "DiagnosticSummary"}
    for panel_id, config in layout["configById"].items():
        if panel_id.startswith("Plot!"):
            assert config["paths"] and all(p["value"].startswith("/bha/") for p in config["paths"])
        if panel_id.startswith("DiagnosticSummary!"):  # every node's /diagnostics, worst first
            assert config["topicToRender"] == "/diagnostics" and config["sortByLevel"] is True
    served = {spec.topic for spec in channel_specs("bha")}
    assert "/diagnostics" in served


def test_launch_rviz_true_starts_rviz2_only_where_installed(monkeypatch):
    module = load_launch_file(monkeypatch)
    entities = module.generate_launch_description().args[0]
    assert "rviz" in {e.args[0] for e in entities if type(e).__name__ == "DeclareLaunchArgument"}
    opaques = [e.kwargs["function"] for e in entities if type(e).__name__ == "OpaqueFunction"]
    assert module.rviz_if_asked in opaques
    run = module.rviz_if_asked
    assert run(SimpleNamespace(launch_configurations={"rviz": "false"})) == []
    # This set-up has no rviz2: the launch says so instead of failing.
    (said,) = run(SimpleNamespace(launch_configurations={"rviz": "true"}))
    assert type(said).__name__ == "LogInfo" and "rviz2 is not installed" in said.kwargs["msg"]
    # With rviz2 in the ament index, rviz2 starts with the installed view.
    import ament_index_python.packages as index
    real = index.get_package_share_directory
    monkeypatch.setattr(index, "get_package_share_directory",
                        lambda pkg: "/opt/ros/x/share/rviz2" if pkg == "rviz2" else real(pkg))
    (node,) = run(SimpleNamespace(launch_configurations={"rviz": "true"}))
    assert node.kwargs["executable"] == "rviz2" and node.kwargs["arguments"][0] == "-d"
    assert Path(node.kwargs["arguments"][1]).is_file()
