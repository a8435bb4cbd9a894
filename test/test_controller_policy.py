"""The controller node running a policy file as its control law, over DDS on the simulator.

simulator (full model, valves, 20 Hz pots and read-back), pressure_command, estimator and
the controller with `policy:=FILE` as processes, on simulated time at half real time. The
policy is fitted in the test on the model's statics (bha_ros.learn.statics_fit: an open-loop
inverse, 0.5-3 cm off); the test shows that it drives the arm through the gateway as the
controller source: the true tip goes from the vented rest toward each target, the
gateway accepts its set-points, and the node says which law runs.
"""
from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from test_closed_loop import Loop, _reachable_targets

from bha_msgs.msg import BellowsPressures, SetpointStatus
from bha_ros.learn.policy import save_policy
from bha_ros.learn.statics_fit import fit_static_reach_policy
from bha_ros.model.build import build_model
from ros_harness import NodeProcesses, Probe
from waiting import wait_until

pytestmark = pytest.mark.ros

ARM = "config/arm.yaml"
SETTLE_S = 3.0


@pytest.fixture(scope="module")
def loop(tmp_path_factory, module_domain_id):
    domain = module_domain_id
    tmp = tmp_path_factory.mktemp("controller_policy")
    policy = tmp / "reach.npz"
    save_policy(policy, fit_static_reach_policy(build_model(ARM), 1000, seed=0, source="sensors"))
    nodes = NodeProcesses(domain, tmp)
    nodes.run("simulator", "-p", "model:=full", "-p", "publish_clock:=true", "-p", "real_time_factor:=0.5")
    nodes.run("pressure_command", "-p", "use_sim_time:=true")
    nodes.run("estimator", "-p", "use_sim_time:=true", "-p", "pressure_topic:=pressure_readback")
    nodes.run("controller", "-p", "use_sim_time:=true", "-p", f"policy:={policy}",
              "-p", "pressure_topic:=pressure_readback")
    probe = Probe(domain)
    lp = Loop(probe)
    probe.subscribe(BellowsPressures, "/bha/pressure_setpoint", depth=2000)
    probe.subscribe(SetpointStatus, "/bha/setpoint_status", depth=500)
    probe.subscribe(DiagnosticArray, "/diagnostics", depth=500)
    try:
        wait_until(lambda: lp.target_pub.get_subscription_count() > 0 and probe.messages("/bha/tip_pose"),
                   120, "the suite to come up")
        yield lp
    finally:
        probe.close()
        for name in ("controller", "estimator", "pressure_command", "simulator"):
            assert nodes.stop_node(name) == 0, nodes.log(name)


def test_the_policy_moves_the_tip_toward_each_target_through_the_gateway(loop):
    assert not loop.probe.messages("/bha/pressure_setpoint"), "set-points before any target"
    reached, start = [], []
    for target in _reachable_targets(3, seed=31):
        start.append(float(np.linalg.norm(loop.tip()[1] - target)))
        loop.send_target(target)
        reached.append(loop.error_after(target, SETTLE_S))
    print("policy: distance before -> after 3 s (mm):",
          ", ".join(f"{s * 1e3:.1f} -> {r * 1e3:.1f}" for s, r in zip(start, reached)))
    # open loop from 1000 statics: 0.5-3 cm off these targets on the statics, from 14-27 cm away
    assert all(r < 0.35 * s for r, s in zip(reached, start)), (start, reached)
    assert max(reached) < 0.04, reached
    setpoints = loop.probe.messages("/bha/pressure_setpoint")
    assert setpoints and {m.source for m in setpoints} == {"controller"}
    assert all(0.0 <= p <= 1.5e5 for m in setpoints for p in m.pressures)
    verdicts = [m for m in loop.probe.messages("/bha/setpoint_status") if m.source == "controller"]
    assert verdicts and all(m.accepted for m in verdicts), {m.reason for m in verdicts if not m.accepted}
    laws = {v.value for m in loop.probe.messages("/diagnostics") for st in m.status
            if st.name.endswith("/controller") for v in st.values if v.key == "control_law"}
    assert len(laws) == 1 and laws.pop().startswith("policy ")
