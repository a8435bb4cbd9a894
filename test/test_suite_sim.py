"""simulator + pressure_command as separate processes over DDS: set-points reach the arm.

A probe node plays the user's own node: it publishes set-points on pressure_setpoint and
watches the measured pressure, arm_state and tip_pose the simulator publishes.
"""
from __future__ import annotations

import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from std_srvs.srv import SetBool, Trigger

from bha_msgs.msg import ArmState, BellowsPressures
from bha_ros.model.build import build_model
from ros_harness import NodeProcesses, Probe
from waiting import wait_until

pytestmark = pytest.mark.ros


@pytest.fixture
def suite(request, ros_domain_id, tmp_path):
    model = request.param
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.run("simulator", "-p", f"model:={model}", "-p", "publish_clock:=true")
    # These tests are not about the watchdog: a loaded machine must not vent the arm
    # between two set-points.
    nodes.run("pressure_command", "-p", "watchdog_timeout:=30.0")
    probe = Probe(ros_domain_id)
    for topic, kind in (("pressure", BellowsPressures), ("arm_state", ArmState), ("tip_pose", PoseStamped)):
        probe.subscribe(kind, f"/bha/{topic}")
    pub = probe.node.create_publisher(BellowsPressures, "/bha/pressure_setpoint", 10)
    try:
        wait_until(lambda: pub.get_subscription_count() > 0 and probe.messages("/bha/arm_state"), 60,
                   "simulator and gateway up")
        yield model, probe, pub, nodes
    finally:
        probe.close()
        for name in ("pressure_command", "simulator"):
            assert nodes.stop_node(name) == 0, nodes.log(name)


def _measured(probe):
    """Last measured pressures, or NaNs before the first message (compares unequal)."""
    msg = probe.last("/bha/pressure")
    return np.full(6, np.nan) if msg is None else np.array(msg.pressures)


@pytest.mark.parametrize("suite", ["paper"], indirect=True)
def test_setpoints_reach_the_simulated_arm(suite):
    model, probe, pub, _ = suite
    target = np.array([500.0, 600.0, 800.0, 500.0, 700.0, 900.0])  # the seed's Table 1, Pa
    pub.publish(BellowsPressures(pressures=list(target)))
    wait_until(lambda: np.allclose(_measured(probe), target, rtol=1e-3), 30,
               "measured pressure to converge to the set-point")
    state = probe.last("/bha/arm_state")
    assert np.allclose(state.pressures, target, rtol=1e-3)
    assert list(state.bellows_names) == ["s1_b1", "s1_b2", "s1_b3", "s2_b1", "s2_b2", "s2_b3"]
    assert len(state.node_positions) == sum(state.node_counts)
    tip = probe.last("/bha/tip_pose").pose.position
    # The undamped paper model, started from rest under its plate loads, swings about its
    # equilibrium; pressure only stiffens it, so the swing never exceeds twice the static
    # deflection of the unpressurised arm (plus 1 mm). It cannot stretch: z is the length.
    model = build_model("config/paper.yaml")
    softest = model.static(np.zeros(6)).tip_position_m
    assert abs(tip.x) <= 2 * abs(softest[0]) + 1e-3
    assert tip.z == pytest.approx(model.static(target).tip_position_m[2], abs=1e-6)


@pytest.mark.parametrize("suite", ["paper"], indirect=True)
@pytest.mark.parametrize("bad", [[np.nan] * 6, [-5.0] * 6, [2e5] * 6, [100.0] * 4])
def test_invalid_setpoint_leaves_the_arm_unchanged(suite, bad):
    _, probe, pub, _ = suite
    good = np.full(6, 700.0)
    pub.publish(BellowsPressures(pressures=list(good)))
    wait_until(lambda: np.allclose(_measured(probe), good, rtol=1e-3), 30, "valid set-point applied")
    pub.publish(BellowsPressures(pressures=[float(v) for v in bad]))
    probe.clear("/bha/arm_state")
    wait_until(lambda: len(probe.messages("/bha/arm_state")) >= 30, 30, "0.3 s of arm_state after the bad input")
    for msg in probe.messages("/bha/arm_state"):
        assert np.allclose(msg.pressures, good, rtol=1e-3)


@pytest.mark.parametrize("suite", ["full"], indirect=True)
def test_full_model_tip_settles_where_its_statics_put_it(suite):
    _, probe, pub, _ = suite
    target = np.array([0.6, 0.2, 0.2, 0.3, 0.3, 0.3]) * 1e5
    static = build_model("config/arm.yaml").static(target).tip_position_m

    def tip_error():
        p = probe.last("/bha/tip_pose").pose.position
        return np.linalg.norm(np.array([p.x, p.y, p.z]) - static)

    def keep_commanding_and_check():
        pub.publish(BellowsPressures(pressures=list(target)))  # within the 1 s watchdog
        # Settled: the pressures are there and the tip is near the static tip (the swing on
        # the way passes through that point while the pressures still rise).
        state = probe.last("/bha/arm_state")
        return np.allclose(state.pressures, target, rtol=1e-3) and tip_error() < 1e-3

    wait_until(keep_commanding_and_check, 90, "the tip to settle within 1 mm of the static equilibrium",
               period_s=0.2)
    assert np.linalg.norm(static[:2]) > 0.05  # the set-point really bends the arm


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


@pytest.mark.parametrize("suite", ["paper"], indirect=True)
def test_pause_freezes_and_reset_returns_to_time_zero(suite):
    _, probe, _, _ = suite
    wait_until(lambda: _stamp(probe.last("/bha/arm_state")) > 0.5, 20, "0.5 s of simulated time")
    probe.clear("/bha/arm_state")
    assert probe.call(SetBool, "/bha/simulator/pause", SetBool.Request(data=True)).success
    # States published before the pause may still be in flight; the paused simulator then
    # repeats its frozen state about once a second. Wait for the same stamp twice in a row.
    def repeated():
        stamps = [_stamp(m) for m in probe.messages("/bha/arm_state")]
        return len(stamps) >= 2 and stamps[-1] == stamps[-2]
    wait_until(repeated, 15, "the frozen state repeated")
    frozen = _stamp(probe.last("/bha/arm_state"))
    assert max(_stamp(m) for m in probe.messages("/bha/arm_state")) == frozen
    probe.clear("/bha/arm_state")
    time.sleep(0.5)  # an observation window, not a synchronisation: nothing may move in it
    assert all(_stamp(m) == frozen for m in probe.messages("/bha/arm_state"))
    assert probe.call(Trigger, "/bha/simulator/reset", Trigger.Request()).success
    assert probe.call(SetBool, "/bha/simulator/pause", SetBool.Request(data=False)).success
    wait_until(lambda: probe.messages("/bha/arm_state"), 15, "arm_state after the reset")
    restarted = [_stamp(m) for m in probe.messages("/bha/arm_state")]
    assert min(restarted) < 0.1 < frozen

