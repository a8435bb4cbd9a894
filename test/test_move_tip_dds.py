"""MoveTip over DDS: `bha move` as a user runs it, preemption, cancel (holds the shape),
frames that cannot be transformed, latched one-shot targets and live gains. Full model,
simulated time (/clock)."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from action_msgs.msg import GoalStatus
from geometry_msgs.msg import PointStamped, PoseStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.action import ActionClient

from bha_msgs.action import MoveTip
from bha_ros.model.build import build_model
from bha_ros.nodes.target_frames import TIP_TARGET_QOS
from ros_harness import NodeProcesses, Probe, node_env
from waiting import wait_until

pytestmark = pytest.mark.ros


def _targets(count: int, seed: int) -> list[np.ndarray]:
    plant = build_model("config/arm.yaml")
    rng = np.random.default_rng(seed)
    return [plant.static(rng.uniform(0.1e5, 1.0e5, 6)).tip_position_m.copy() for _ in range(count)]


@pytest.fixture(scope="module")
def graph(tmp_path_factory, module_domain_id):
    tmp = tmp_path_factory.mktemp("move_tip")
    nodes = NodeProcesses(module_domain_id, tmp)
    nodes.run("simulator", "-p", "model:=full", "-p", "publish_clock:=true")
    nodes.run("pressure_command", "-p", "use_sim_time:=true")
    nodes.run("controller", "-p", "use_sim_time:=true", "-p", "feedback:=truth")
    probe = Probe(module_domain_id)
    probe.subscribe(PoseStamped, "/bha/tip_pose", depth=50)
    client = ActionClient(probe.node, MoveTip, "/bha/move_tip")
    try:
        wait_until(lambda: client.server_is_ready() and probe.messages("/bha/tip_pose"), 120, "the suite up")
        yield module_domain_id, nodes, probe, client
    finally:
        probe.close()
        for name in ("controller", "pressure_command", "simulator"):
            assert nodes.stop_node(name) == 0, nodes.log(name)


def _tip(probe) -> tuple[float, np.ndarray]:
    msg = probe.last("/bha/tip_pose")
    p = msg.pose.position
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, np.array([p.x, p.y, p.z])


def _bha_move(domain: int, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "bha_ros", "move", *args], env=node_env(domain),
                          capture_output=True, text=True, timeout=300)


def _send(probe, client, target, tolerance=2e-3, duration=0.0, feedback=None):
    goal = MoveTip.Goal(tolerance=tolerance, duration=duration)
    goal.target.header.frame_id = "bha_base"
    goal.target.point.x, goal.target.point.y, goal.target.point.z = (float(v) for v in target)
    sent = client.send_goal_async(goal, feedback_callback=feedback)
    wait_until(sent.done, 30, "goal response")
    handle = sent.result()
    assert handle.accepted
    return handle


def test_bha_move_prints_feedback_and_settles(graph):
    domain, _, probe, _ = graph
    target = _targets(1, seed=5)[0]
    run = _bha_move(domain, *(f"{v:.5f}" for v in target), "--tolerance", "0.002")
    assert run.returncode == 0, run.stdout + run.stderr
    lines = run.stdout.splitlines()
    assert any(line.startswith("moving") for line in lines) and any(line.startswith("settling") for line in lines)
    assert lines[-1].startswith("settled: error ") and "(settled)" in lines[-1]
    settled_mm = float(lines[-1].split("error ")[1].split(" mm")[0])
    assert settled_mm < 2.0
    assert np.linalg.norm(_tip(probe)[1] - np.round(target, 5)) < 3e-3


def test_frame_without_transform_is_refused_with_the_reason(graph):
    domain, nodes, probe, _ = graph
    run = _bha_move(domain, "0.0", "0.0", "0.25", "--frame", "world")
    assert run.returncode == 1
    assert "aborted" in run.stdout and "tf2_ros is not installed" in run.stdout, run.stdout
    pub = probe.node.create_publisher(PointStamped, "/bha/tip_target", TIP_TARGET_QOS)
    wait_until(lambda: pub.get_subscription_count() > 1, 30, "controller on tip_target")
    msg = PointStamped()
    msg.header.frame_id = "world"
    msg.point.z = 0.25
    pub.publish(msg)
    wait_until(lambda: "tip_target refused: frame_id 'world' cannot be transformed" in nodes.log("controller"),
               30, "the controller to refuse the target in 'world'")


def test_new_goal_preempts_and_cancel_holds_the_shape(graph):
    _, _, probe, client = graph
    plant = build_model("config/arm.yaml")
    # Two far-apart targets: bent one way, then the other (tips of the plant itself).
    a, b = (plant.static(np.array(bar) * 1e5).tip_position_m.copy()
            for bar in ([0.5, 0.2, 0.2, 0.5, 0.2, 0.2], [0.2, 0.5, 0.5, 0.2, 0.5, 0.5]))
    phases = []
    first = _send(probe, client, a, duration=4.0, feedback=lambda f: phases.append(f.feedback.phase))
    wait_until(lambda: len(phases) > 5, 60, "feedback of the first goal")
    second = _send(probe, client, b, duration=4.0)
    res_a = first.get_result_async()
    wait_until(res_a.done, 30, "first goal's result")
    assert res_a.result().status == GoalStatus.STATUS_ABORTED
    assert res_a.result().result.message == "preempted by a newer goal"
    start, from_m = _tip(probe)
    wait_until(lambda: _tip(probe)[0] > start + 1.5, 120, "1.5 s of the second move")
    cancel = second.cancel_goal_async()
    res_b = second.get_result_async()
    wait_until(lambda: cancel.done() and res_b.done(), 30, "cancel and second goal's result")
    assert res_b.result().status == GoalStatus.STATUS_CANCELED
    # Held: after the swing of stopping has died out the tip stays put, short of b.
    t0, _ = _tip(probe)
    wait_until(lambda: _tip(probe)[0] > t0 + 2.0, 120, "2 s after the cancel")
    t1, held = _tip(probe)
    wait_until(lambda: _tip(probe)[0] > t1 + 2.0, 120, "2 s more")
    assert np.linalg.norm(_tip(probe)[1] - held) < 1e-3
    # 1.5 s into a 4 s minimum-jerk move the command has covered a third of the way: the
    # held tip is well short of b.
    assert np.linalg.norm(held - b) > 0.4 * np.linalg.norm(from_m - b), (held, from_m, b)


def test_one_shot_latched_target_sent_before_discovery_is_taken(graph):
    domain, _, probe, _ = graph
    target = _targets(1, seed=21)[0]
    other = Probe(domain, name="one_shot")   # a new participant: the controller is not matched yet
    try:
        pub = other.node.create_publisher(PointStamped, "/bha/tip_target", TIP_TARGET_QOS)
        msg = PointStamped()
        msg.header.frame_id = "bha_base"
        msg.point.x, msg.point.y, msg.point.z = (float(v) for v in target)
        matched_at_publish = pub.get_subscription_count()
        pub.publish(msg)
        assert matched_at_publish == 0
        wait_until(lambda: np.linalg.norm(_tip(probe)[1] - target) < 2e-3, 120,
                   "the tip within 2 mm of the one-shot target")
    finally:
        other.close()


def test_gains_are_live_and_fixed_ones_say_why(graph):
    _, _, probe, _ = graph

    def set_param(name, value):
        req = SetParameters.Request(parameters=[Parameter(name=name, value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=value))])
        return probe.call(SetParameters, "/bha/controller/set_parameters", req).results[0]

    for name, value in (("ki", 2.0), ("kp", 0.1), ("transition", 1.0), ("feedback_filter", 0.08)):
        assert set_param(name, value).successful, name
    fixed = set_param("max_pressure", 1.0e5)
    assert not fixed.successful and "read-only" in fixed.reason.lower()
