"""Closed loop over DDS (full model): simulator, pressure_command and controller as processes.

The controller's model is wrong on purpose: axial stiffness +20 %, effective area -20 %
(its pressure-to-elongation gain is a third off) and bending stiffness (E) +20 % relative
to the simulator's. Time is the simulator's (/clock), so "3 s" means simulated seconds
however fast this machine runs.
"""
from __future__ import annotations

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PointStamped, PoseStamped, WrenchStamped

from bha_ros.model.build import build_model
from bha_ros.nodes.target_frames import TIP_TARGET_QOS
from ros_harness import NodeProcesses, Probe
from waiting import wait_until

pytestmark = pytest.mark.ros

TOLERANCE_M = 2e-3
SETTLE_S = 3.0
ARM = "config/arm.yaml"


def _wrong_model_config(path) -> str:
    data = yaml.safe_load(open(ARM))
    b = data["bellows"]
    b["axial_stiffness"]["value"] *= 1.2
    b["effective_area"]["value"] *= 0.8
    b["youngs_modulus"]["value"] *= 1.2
    for key in ("axial_stiffness", "effective_area", "youngs_modulus"):
        b[key]["source"] = "test: deliberately wrong controller model"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def _reachable_targets(count: int, seed: int) -> list[np.ndarray]:
    """Tips of the simulator's own model at random pressures within 0..1 bar."""
    plant = build_model(ARM)
    rng = np.random.default_rng(seed)
    return [plant.static(rng.uniform(0.0, 1.0e5, 6)).tip_position_m.copy() for _ in range(count)]


class Loop:
    def __init__(self, probe: Probe) -> None:
        self.probe = probe
        probe.subscribe(PoseStamped, "/bha/tip_pose", depth=50)
        self.target_pub = probe.node.create_publisher(PointStamped, "/bha/tip_target", TIP_TARGET_QOS)
        self.wrench_pub = probe.node.create_publisher(WrenchStamped, "/bha/tip_wrench", 10)

    def tip(self) -> tuple[float, np.ndarray]:
        msg = self.probe.last("/bha/tip_pose")
        p = msg.pose.position
        return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, np.array([p.x, p.y, p.z])

    def send_target(self, xyz) -> None:
        msg = PointStamped()
        msg.header.frame_id = "bha_base"
        msg.point.x, msg.point.y, msg.point.z = (float(v) for v in xyz)
        self.target_pub.publish(msg)

    def send_wrench(self, fx: float) -> None:
        msg = WrenchStamped()
        msg.wrench.force.x = float(fx)
        self.wrench_pub.publish(msg)

    def error_after(self, target, seconds: float) -> float:
        """Tip error (m) once `seconds` of simulated time have passed from now."""
        start, _ = self.tip()
        wait_until(lambda: self.tip()[0] >= start + seconds, 30 * seconds + 30,
                   f"{seconds} s of simulated time")
        return float(np.linalg.norm(self.tip()[1] - np.asarray(target)))


@pytest.fixture(scope="module")
def loop(tmp_path_factory, module_domain_id):
    domain = module_domain_id
    tmp = tmp_path_factory.mktemp("closed_loop")
    nodes = NodeProcesses(domain, tmp)
    # Half real time: the test is about the loop in simulated time, and a loaded machine must
    # not starve the controller of the wall time one simulated second needs.
    nodes.run("simulator", "-p", "model:=full", "-p", "publish_clock:=true", "-p", "real_time_factor:=0.5")
    nodes.run("pressure_command", "-p", "use_sim_time:=true")
    nodes.run("controller", "-p", f"model_config:={_wrong_model_config(tmp / 'wrong.yaml')}",
                "-p", "use_sim_time:=true", "-p", "feedback:=truth")
    probe = Probe(domain)
    lp = Loop(probe)
    try:
        wait_until(lambda: lp.target_pub.get_subscription_count() > 0 and probe.messages("/bha/tip_pose")
                   and lp.wrench_pub.get_subscription_count() > 0, 120, "the suite to come up")
        yield lp
    finally:
        probe.close()
        for name in ("controller", "pressure_command", "simulator"):
            assert nodes.stop_node(name) == 0, nodes.log(name)


def test_ten_random_reachable_targets_within_2mm_in_3s(loop):
    errors = []
    for target in _reachable_targets(10, seed=2026):
        loop.send_target(target)
        errors.append(loop.error_after(target, SETTLE_S))
    print("tip errors after 3 s (mm):", " ".join(f"{e * 1e3:.2f}" for e in errors))
    assert max(errors) < TOLERANCE_M, [f"{e * 1e3:.2f} mm" for e in errors]


def test_lateral_tip_load_step_rejected(loop):
    target = _reachable_targets(1, seed=7)[0]
    loop.send_target(target)
    assert loop.error_after(target, SETTLE_S) < TOLERANCE_M
    loop.send_wrench(1.0)  # 1 N along x
    try:
        assert loop.error_after(target, SETTLE_S) < TOLERANCE_M
    finally:
        loop.send_wrench(0.0)
        loop.error_after(target, SETTLE_S)


def test_unreachable_then_reachable_without_windup(loop):
    loop.send_target([0.5, 0.0, 0.1])  # far outside the workspace
    far_error = loop.error_after([0.5, 0.0, 0.1], SETTLE_S)
    assert far_error > 0.1  # it cannot get there ...
    target = _reachable_targets(1, seed=11)[0]
    loop.send_target(target)
    assert loop.error_after(target, SETTLE_S) < TOLERANCE_M  # ... and no wind-up delays the next one
