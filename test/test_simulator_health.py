"""The simulator node when its model fails, over DDS: a refused wrench changes nothing; a
load the model cannot represent stops the integration with ERROR and its cause on
/diagnostics, no state is published while it is stopped, and reset brings it back."""
from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, WrenchStamped
from std_srvs.srv import Trigger

from bha_msgs.msg import ArmState, BellowsPressures
from ros_harness import NodeProcesses, Probe
from waiting import wait_until

pytestmark = pytest.mark.ros
STATE_TOPICS = ("/bha/arm_state", "/bha/tip_pose", "/bha/pressure")


def _simulator_status(probe) -> list[DiagnosticStatus]:
    return [st for msg in probe.messages("/diagnostics") for st in msg.status if st.name.endswith("simulator")]


def _all_finite(probe) -> bool:
    for msg in probe.messages("/bha/arm_state"):
        values = [*msg.pressures, *msg.bellows_lengths, *(c for p in msg.node_positions for c in (p.x, p.y, p.z))]
        if not np.all(np.isfinite(values)):
            return False
    return all(np.isfinite([m.pose.position.x, m.pose.position.y, m.pose.position.z]).all()
               for m in probe.messages("/bha/tip_pose"))


def _wrench(fx: float) -> WrenchStamped:
    msg = WrenchStamped()
    msg.wrench.force.x = fx
    return msg


def test_failure_stops_publishing_reports_error_and_reset_recovers(ros_domain_id, tmp_path):
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.run("simulator", "-p", "model:=paper")
    probe = Probe(ros_domain_id)
    probe.subscribe(DiagnosticArray, "/diagnostics")
    probe.subscribe(ArmState, "/bha/arm_state")
    probe.subscribe(PoseStamped, "/bha/tip_pose")
    probe.subscribe(BellowsPressures, "/bha/pressure")
    wrench = probe.node.create_publisher(WrenchStamped, "/bha/tip_wrench", 10)
    try:
        wait_until(lambda: wrench.get_subscription_count() > 0 and probe.messages("/bha/arm_state")
                   and _simulator_status(probe), 60, "simulator up")
        # 1e308 N is not a load: refused, the simulation runs on, diagnostics stay OK
        wrench.publish(_wrench(1e308))
        seen = len(_simulator_status(probe))
        wait_until(lambda: len(_simulator_status(probe)) >= seen + 2, 15, "two more diagnostics")
        assert all(st.level == DiagnosticStatus.OK for st in _simulator_status(probe))
        assert _all_finite(probe)
        # 90 N at the tip of the linear model: metres of deflection, outside its bounds
        wrench.publish(_wrench(90.0))
        wait_until(lambda: any(st.level == DiagnosticStatus.ERROR for st in _simulator_status(probe)), 30,
                   "ERROR on /diagnostics")
        error = next(st for st in _simulator_status(probe) if st.level == DiagnosticStatus.ERROR)
        assert "outside the model's bounds" in error.message
        assert _all_finite(probe)
        # stopped: alive (diagnostics go on, ERROR), but no state at all, not even a stale one
        for topic in STATE_TOPICS:
            probe.clear(topic)
        seen = len(_simulator_status(probe))
        wait_until(lambda: len(_simulator_status(probe)) >= seen + 2, 15, "diagnostics while stopped")
        assert all(st.level == DiagnosticStatus.ERROR for st in _simulator_status(probe)[seen:])
        assert all(not probe.messages(topic) for topic in STATE_TOPICS)
        # reset: at rest, wrench zero, publishing and OK again
        reply = probe.call(Trigger, "/bha/simulator/reset", Trigger.Request())
        assert reply.success
        wait_until(lambda: len(probe.messages("/bha/arm_state")) >= 5, 15, "arm_state after reset")
        seen = len(_simulator_status(probe))
        wait_until(lambda: len(_simulator_status(probe)) > seen, 15, "diagnostics after reset")
        assert _simulator_status(probe)[-1].level == DiagnosticStatus.OK
        assert _all_finite(probe)
    finally:
        probe.close()
        assert nodes.stop_node("simulator") == 0, nodes.log("simulator")
