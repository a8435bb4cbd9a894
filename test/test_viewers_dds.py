"""What RViz and Foxglove would read, checked over DDS: the latched robot_description whose
links are the /tf frames, the tracking markers, and every topic the shipped views name."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PointStamped
from std_msgs.msg import String
from test_viewers import urdf_tree
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker, MarkerArray

from bha_ros.model.build import build_model
from bha_ros.nodes.target_frames import TIP_TARGET_QOS
from bha_ros.nodes.tf_broadcast import TF_STATIC_QOS
from bha_ros.nodes.viewer_topics import ROBOT_DESCRIPTION_QOS
from ros_harness import NodeProcesses, Probe
from waiting import wait_until

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]


def _view_topics() -> set[str]:
    rviz = yaml.safe_load((ROOT / "rviz" / "bha.rviz").read_text())
    topics = set()
    for display in rviz["Visualization Manager"]["Displays"]:
        for key in ("Topic", "Description Topic"):
            if key in display:
                topics.add(display[key]["Value"])
    foxglove = json.loads((ROOT / "foxglove" / "bha.json").read_text())
    for config in foxglove["configById"].values():
        topics |= set(config.get("topics", {}))
        topics |= {p["value"].split(".")[0] for p in config.get("paths", [])}
    return topics


def test_viewers_find_model_frames_markers_and_topics(ros_domain_id, tmp_path):
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.run("simulator", "-p", "model:=full", "-p", "publish_clock:=true")
    nodes.run("pressure_command", "-p", "use_sim_time:=true")
    nodes.run("controller", "-p", "use_sim_time:=true", "-p", "feedback:=truth")
    probe = Probe(ros_domain_id)
    try:
        probe.subscribe(TFMessage, "/tf")
        probe.subscribe(MarkerArray, "/bha/tracking_markers")
        target_pub = probe.node.create_publisher(PointStamped, "/bha/tip_target", TIP_TARGET_QOS)
        wait_until(lambda: target_pub.get_subscription_count() > 1 and probe.messages("/tf"), 120, "the suite up")
        # A viewer that joins late still gets the model and the static frames (latched).
        got = {"/bha/robot_description": [], "/tf_static": []}
        probe.node.create_subscription(String, "/bha/robot_description", got["/bha/robot_description"].append,
                                       ROBOT_DESCRIPTION_QOS)
        probe.node.create_subscription(TFMessage, "/tf_static", got["/tf_static"].append, TF_STATIC_QOS)
        wait_until(lambda: all(got.values()), 30, "latched robot_description and /tf_static")
        links, parent_of = urdf_tree(got["/bha/robot_description"][0].data)
        tf_edges = {t.child_frame_id: t.header.frame_id for t in probe.last("/tf").transforms}
        (mount,) = got["/tf_static"][0].transforms
        assert parent_of == tf_edges and set(links) == set(tf_edges) | {mount.child_frame_id}
        rviz = yaml.safe_load((ROOT / "rviz" / "bha.rviz").read_text())
        assert rviz["Visualization Manager"]["Global Options"]["Fixed Frame"] == mount.header.frame_id

        target = build_model("config/arm.yaml").static(np.array([0.9e5, 0.1e5, 0.3e5, 0.2e5, 0.6e5, 0.4e5]))
        msg = PointStamped()
        msg.header.frame_id = "bha_base"
        msg.point.x, msg.point.y, msg.point.z = (float(v) for v in target.tip_position_m)

        def markers_show_the_move():
            last = probe.last("/bha/tracking_markers")
            if last is None:
                return False
            by_ns = {m.ns: m for m in last.markers}
            sphere, path = by_ns["tip_target"], by_ns["tip_path"]
            return (sphere.action == Marker.ADD and np.allclose([sphere.pose.position.x, sphere.pose.position.y,
                                                                 sphere.pose.position.z], target.tip_position_m)
                    and len(path.points) >= 5)
        target_pub.publish(msg)
        wait_until(markers_show_the_move, 120, "target sphere and a tip path of 5+ points")
        assert probe.last("/bha/tracking_markers").markers[0].header.frame_id == "bha_base"

        live = dict(probe.node.get_topic_names_and_types())
        missing = _view_topics() - set(live)
        assert not missing, f"the shipped views name topics nobody offers: {sorted(missing)}"
    finally:
        probe.close()
        for name in ("controller", "pressure_command", "simulator"):
            assert nodes.stop_node(name) == 0, nodes.log(name)
