"""A session driven by MoveTip is in its bag: the recorder records the action's topics
(feedback, status, the goal/cancel/result introspection events) and `bha plot` draws the
goal's target in tracking.png. Full model, simulated time, feedback from the truth."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped

from bha_ros.bag import BagReader
from bha_ros.model.build import build_model
from ros_harness import NodeProcesses, Probe, node_env, wait_until

pytestmark = pytest.mark.ros

ACTION = "/bha/move_tip/_action"
RECORDED = {f"{ACTION}/feedback": "bha_msgs/action/MoveTip_FeedbackMessage",
            f"{ACTION}/status": "action_msgs/msg/GoalStatusArray",
            f"{ACTION}/send_goal/_service_event": "bha_msgs/action/MoveTip_SendGoal_Event",
            f"{ACTION}/get_result/_service_event": "bha_msgs/action/MoveTip_GetResult_Event"}


def test_bha_move_session_is_recorded_and_plotted(tmp_path, ros_domain_id):
    target = build_model("config/arm.yaml").static(np.full(6, 0.4e5)).tip_position_m
    bag = tmp_path / "bag"
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.run("simulator", "-p", "model:=full", "-p", "publish_clock:=true")
    nodes.run("pressure_command", "-p", "use_sim_time:=true")
    nodes.run("controller", "-p", "use_sim_time:=true", "-p", "feedback:=truth")
    nodes.run("recorder", "-p", f"output:={bag}")
    probe = Probe(ros_domain_id)
    probe.subscribe(PoseStamped, "/bha/tip_pose", depth=10)

    def recorded(topic: str) -> bool:
        return any(i.node_name == "recorder" for i in probe.node.get_subscriptions_info_by_topic(topic))

    try:
        wait_until(lambda: probe.messages("/bha/tip_pose") and all(recorded(t) for t in RECORDED), 120,
                   "the suite up and the recorder on the action's topics")
        run = subprocess.run([sys.executable, "-m", "bha_ros", "move", *(f"{v:.5f}" for v in target),
                              "--tolerance", "0.003"], env=node_env(ros_domain_id),
                             capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stdout + run.stderr
    finally:
        probe.close()
        stopped = {name: nodes.stop_node(name) for name in ("recorder", "controller", "pressure_command",
                                                            "simulator")}
    assert stopped["recorder"] == 0, nodes.log("recorder")
    recorder_log = nodes.log("recorder")
    assert "not recording" not in recorder_log, recorder_log

    with BagReader(bag) as reader:
        types = {t.name: t.msgtype for t in reader.topics.values() if t.message_count}
    assert {t: types.get(t) for t in RECORDED} == RECORDED

    out = tmp_path / "plots"
    plot = subprocess.run([sys.executable, "-m", "bha_ros", "plot", str(bag), "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert plot.returncode == 0, plot.stdout + plot.stderr
    assert (out / "tracking.png").stat().st_size > 10_000
    (row,) = json.loads((out / "summary.json").read_text())["targets"]
    assert np.allclose(np.array(row["target_mm"]) / 1e3, np.round(target, 5), atol=1e-5)
    assert row["settled_error_mm"] < 3.0
