"""Closed loop over DDS on the estimate only: what the real arm can do without motion capture.

simulator (full model, valve lag, 20 Hz pots and pressure read-back), pressure_command,
estimator (pots + read-back) and controller as processes; the controller's model is wrong
as in test_closed_loop (axial stiffness +20 %, effective area -20 %, bending +20 %) and it
sees only `tip_estimate`. The errors are measured against the simulator's truth (tip_pose).
Simulated time throughout (/clock), the simulator paced at a quarter of the wall clock
(real_time_factor 0.25). The nodes' computing time is still loop latency in simulated time
(the simulator does not wait for them); the controller's defaults (no filter of its own on
the estimate, ki 2 1/s) keep the loop within the bound up to about 0.15 s of it, measured
without DDS in test_control_sampled_loop.py; the controller reports the latency it sees
(feedback_age_max_s on /diagnostics), printed and bounded here.
"""
from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseWithCovarianceStamped
from test_closed_loop import SETTLE_S, Loop, _reachable_targets, _wrong_model_config

from ros_harness import NodeProcesses, Probe
from waiting import wait_until

pytestmark = pytest.mark.ros

TOLERANCE_M = 5e-3  # the goal on the estimate (pots: 1.6 mm a count)
# Bound (s, simulated) on the typical feedback age, the median of the controller's per-second
# maxima: the computing latency test_control_sampled_loop.py shows the loop settling within
# TOLERANCE_M with, held all along (0.3 s rings it). The median, not the largest: a lone
# stall is no sustained latency (two runs here: medians 0.010 and 0.000 s, their largest
# seconds 0.040 and 0.190 s; the ages count in steps of /clock).
FEEDBACK_AGE_MEDIAN_MAX_S = 0.1


@pytest.fixture(scope="module")
def loop(tmp_path_factory, module_domain_id):
    domain = module_domain_id
    tmp = tmp_path_factory.mktemp("closed_loop_estimate")
    nodes = NodeProcesses(domain, tmp)
    nodes.run("simulator", "-p", "model:=full", "-p", "publish_clock:=true", "-p", "real_time_factor:=0.25")
    nodes.run("pressure_command", "-p", "use_sim_time:=true")
    nodes.run("estimator", "-p", "use_sim_time:=true", "-p", "pressure_topic:=pressure_readback")
    nodes.run("controller", "-p", f"model_config:={_wrong_model_config(tmp / 'wrong.yaml')}",
                "-p", "use_sim_time:=true", "-p", "feedback:=estimate")
    probe = Probe(domain)
    lp = Loop(probe)
    probe.subscribe(PoseWithCovarianceStamped, "/bha/tip_estimate", depth=50)
    probe.subscribe(DiagnosticArray, "/diagnostics", depth=2000)
    try:
        wait_until(lambda: lp.target_pub.get_subscription_count() > 0 and probe.messages("/bha/tip_pose")
                   and probe.messages("/bha/tip_estimate"), 120, "the suite to come up")
        yield lp
    finally:
        probe.close()
        for name in ("controller", "estimator", "pressure_command", "simulator"):
            assert nodes.stop_node(name) == 0, nodes.log(name)


def _swing(loop, seconds: float) -> float:
    """Largest distance of the true tip from its mean over the next `seconds` (m)."""
    start, _ = loop.tip()
    wait_until(lambda: loop.tip()[0] >= start + seconds, 30 * seconds + 30, f"{seconds} s of simulated time")
    stamp = lambda m: m.header.stamp.sec + m.header.stamp.nanosec * 1e-9  # noqa: E731
    tips = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z]
                     for m in loop.probe.messages("/bha/tip_pose") if stamp(m) >= start])
    return float(np.linalg.norm(tips - tips.mean(axis=0), axis=1).max())


def _estimate(loop) -> np.ndarray:
    p = loop.probe.last("/bha/tip_estimate").pose.pose.position
    return np.array([p.x, p.y, p.z])


def _feedback_ages(loop) -> list[float]:
    """The controller's largest feedback age of each diagnostics period so far, s."""
    return [float(v.value) for m in loop.probe.messages("/diagnostics") for st in m.status
            if st.name.endswith("/controller") for v in st.values if v.key == "feedback_age_max_s"]


def test_ten_seeded_targets_within_5mm_of_truth_after_3s_on_the_estimate(loop):
    errors, estimate_errors, estimator_errors = [], [], []
    for target in _reachable_targets(10, seed=2026):
        loop.send_target(target)
        errors.append(loop.error_after(target, SETTLE_S))
        estimate = _estimate(loop)
        estimate_errors.append(float(np.linalg.norm(estimate - target)))
        estimator_errors.append(float(np.linalg.norm(estimate - loop.tip()[1])))
    mm = lambda values: " ".join(f"{e * 1e3:.2f}" for e in values)  # noqa: E731
    print("true tip errors after 3 s on the estimate (mm):", mm(errors))
    print("estimate - target (mm):", mm(estimate_errors))
    print("estimate - truth (mm):", mm(estimator_errors))
    ages = _feedback_ages(loop)
    print(f"controller's feedback age, largest per second (simulated s): median {np.median(ages):.3f}, "
          f"max {max(ages):.3f}")
    assert max(errors) <= TOLERANCE_M, [f"{e * 1e3:.2f} mm" for e in errors]
    # The loop ran within the latency its settling is shown for. The ages mean something only
    # if the estimates carry the simulator's (simulated) time: the controller counts no
    # unstamped feedback and none from the future, so either would leave the ages at 0.0.
    assert len(ages) >= 10 and np.median(ages) <= FEEDBACK_AGE_MEDIAN_MAX_S, ages
    stamp = loop.probe.last("/bha/tip_estimate").header.stamp
    estimate_s = stamp.sec + stamp.nanosec * 1e-9
    assert abs(estimate_s - loop.tip()[0]) < 1.0, f"latest estimate stamped {estimate_s} s, tip_pose {loop.tip()[0]} s"
    # Settled means settled: with the 20 Hz pots, the filters and the valve lag in the loop,
    # the tip stays within the settled bound while it holds (no growing oscillation); what
    # remains is the wander the estimate's noise (about 1-2 mm) drives.
    swing = _swing(loop, 3.0)
    print(f"swing while holding the last target: {swing * 1e3:.2f} mm")
    assert swing < TOLERANCE_M


def test_unreachable_then_reachable_without_windup_on_the_estimate(loop):
    loop.send_target([0.5, 0.0, 0.1])
    assert loop.error_after([0.5, 0.0, 0.1], SETTLE_S) > 0.1
    target = _reachable_targets(1, seed=11)[0]
    loop.send_target(target)
    assert loop.error_after(target, SETTLE_S) <= TOLERANCE_M
