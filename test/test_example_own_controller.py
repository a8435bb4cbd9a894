"""The own-controller template (examples/own_controller.py) run as a user runs it: the suite
from `bha bringup --no-controller`, the template as its own process, a target over DDS;
the simulated tip must settle on it. Its law is also checked on the model alone."""
from __future__ import annotations

import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped, PoseStamped

from bha_ros.control.model_adapter import ArmTipModel
from bha_ros.model.build import build_model
from ros_harness import Probe, node_env
from waiting import wait_until

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "own_controller.py"
NOMINAL_PA = 0.3e5
TOLERANCE_M = 2e-3


def _target() -> np.ndarray:
    """A reachable tip: the model's equilibrium with two bellows above the template's start."""
    u = np.full(6, NOMINAL_PA)
    u[0] += 0.3e5
    u[4] += 0.2e5
    return ArmTipModel(build_model("config/arm.yaml")).static_tip(u)


def _law():
    sys.path.insert(0, str(EXAMPLE.parent))
    try:
        from own_controller import JacobianIntegralLaw
    finally:
        sys.path.pop(0)
    return JacobianIntegralLaw


def test_template_law_settles_the_model_on_a_reachable_target():
    model = build_model("config/arm.yaml")
    law = _law()(ArmTipModel(build_model("config/arm.yaml")), start_pa=NOMINAL_PA)
    target = _target()
    tip = model.reset(np.full(6, NOMINAL_PA)).tip_position_m
    u = law.u.copy()
    per_update = int(round(0.05 / model.dt_s))
    for k in range(int(round(8.0 / model.dt_s))):
        if k % per_update == 0:
            u = law.update(tip, target, 0.05).copy()
        tip = model.step(u).tip_position_m
    assert np.linalg.norm(tip - target) < TOLERANCE_M
    assert np.all((0 <= u) & (u <= law.max_pa))


@pytest.mark.ros
def test_template_in_the_suite_steers_the_simulated_tip(ros_domain_id, tmp_path):
    env = node_env(ros_domain_id)
    bringup = subprocess.Popen([sys.executable, "-m", "bha_ros", "bringup", "--no-controller",
                                "--log-dir", str(tmp_path)], env=env, stderr=subprocess.DEVNULL)
    log = open(tmp_path / "own_controller.log", "w")
    own = subprocess.Popen([sys.executable, str(EXAMPLE), "--ros-args", "-r", "__ns:=/bha"], env=env,
                           stdout=log, stderr=subprocess.STDOUT)
    probe = Probe(ros_domain_id)
    probe.subscribe(PoseStamped, "/bha/tip_pose")
    pub = probe.node.create_publisher(PointStamped, "/bha/tip_target", 10)
    target = _target()
    done = threading.Event()

    def send_target() -> None:
        msg = PointStamped()
        msg.header.frame_id = "bha_base"
        msg.point.x, msg.point.y, msg.point.z = (float(v) for v in target)
        while not done.wait(0.5):
            pub.publish(msg)

    threading.Thread(target=send_target, daemon=True).start()
    try:
        def error() -> float:
            last = probe.last("/bha/tip_pose")
            if last is None:
                return np.inf
            p = last.pose.position
            return float(np.linalg.norm(np.array([p.x, p.y, p.z]) - target))

        wait_until(lambda: error() < TOLERANCE_M, 120, f"the tip within {TOLERANCE_M * 1e3:g} mm of the target")
        assert {("own_controller", "/bha"), ("pressure_command", "/bha")} <= set(
            probe.node.get_node_names_and_namespaces())
        assert ("controller", "/bha") not in probe.node.get_node_names_and_namespaces()
    finally:
        done.set()
        probe.close()
        for proc in (own, bringup):
            proc.send_signal(signal.SIGINT)
        assert own.wait(30) == 0, (tmp_path / "own_controller.log").read_text()
        assert bringup.wait(60) == 0
        log.close()
