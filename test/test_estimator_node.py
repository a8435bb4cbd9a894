"""The estimator node without measured pressures (pots only), as a lab without a read-back runs it.

simulator (pots at 20 Hz) and `estimator` with `pressure_topic:=""`: the estimator says it
corrects at the pressures inferred from the lengths, and its tip, averaged over ten
estimates, is within the estimator's p95 goal (8 mm) of the simulator's truth once the arm
holds a bent shape (single estimates carry the pots' noise through the 0.1 s filter; the
accuracy over the workspace is bench/estimator_accuracy.py's).
"""
from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped

from bha_msgs.msg import BellowsPressures
from ros_harness import NodeProcesses, Probe
from waiting import wait_until

pytestmark = pytest.mark.ros

NAMES = ["s1_b1", "s1_b2", "s1_b3", "s2_b1", "s2_b2", "s2_b3"]
PRESSURES_PA = [0.9e5, 0.2e5, 0.4e5, 0.1e5, 0.7e5, 0.3e5]


def _status(probe: Probe) -> str:
    for msg in reversed(probe.messages("/diagnostics")):
        for st in msg.status:
            if st.name.endswith("/estimator"):
                return st.message
    return ""


def _position(pose) -> np.ndarray:
    return np.array([pose.position.x, pose.position.y, pose.position.z])


def test_estimator_without_pressures_corrects_at_inferred_pressures(module_domain_id, tmp_path):
    nodes = NodeProcesses(module_domain_id, tmp_path)
    nodes.run("simulator", "-p", "model:=full", "-p", "publish_clock:=true")
    nodes.run("estimator", "-p", "use_sim_time:=true", "-p", "pressure_topic:=''")
    probe = Probe(module_domain_id)
    try:
        probe.subscribe(PoseStamped, "/bha/tip_pose", depth=10)
        probe.subscribe(PoseWithCovarianceStamped, "/bha/tip_estimate", depth=10)
        probe.subscribe(DiagnosticArray, "/diagnostics", depth=100)
        command = probe.node.create_publisher(BellowsPressures, "/bha/sim/pressure_command", 10)
        wait_until(lambda: command.get_subscription_count() > 0 and probe.messages("/bha/tip_estimate")
                   and probe.messages("/bha/tip_pose"), 120, "simulator and estimator to come up")
        start = probe.last("/bha/tip_pose").header.stamp.sec
        command.publish(BellowsPressures(names=NAMES, pressures=PRESSURES_PA))
        # 4 s of simulated time: the trunk settles, the filter and the correction follow.
        wait_until(lambda: probe.last("/bha/tip_pose").header.stamp.sec >= start + 4
                   and "inferred from the lengths" in _status(probe), 120, "4 s with the length correction")
        errors = []
        for _ in range(10):  # ten fresh estimates, a pot period apart
            seen = probe.last("/bha/tip_estimate").header.stamp
            wait_until(lambda seen=seen: probe.last("/bha/tip_estimate").header.stamp != seen, 30, "the next estimate")
            errors.append(np.linalg.norm(_position(probe.last("/bha/tip_estimate").pose.pose)
                                         - _position(probe.last("/bha/tip_pose").pose)))
        print("estimate - truth without pressures (mm):", " ".join(f"{e * 1e3:.2f}" for e in errors),
              f"; status: {_status(probe)}")
        assert np.mean(errors) <= 8e-3
    finally:
        probe.close()
        for name in ("estimator", "simulator"):
            assert nodes.stop_node(name) == 0, nodes.log(name)
