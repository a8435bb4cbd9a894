"""The controller's end-effector actions over DDS against the simulator: `bha gripper` and
`bha rotate` as a user runs them (reached only when the simulated joint is there), a target
out of range refused in one line with nothing sent, the GripperCommand result fields, and the
held channels sent as end-effector-only set-points under the controller's name. Full model,
simulated time."""
from __future__ import annotations

import math
import subprocess
import sys

import pytest
from action_msgs.msg import GoalStatus
from control_msgs.action import GripperCommand
from rclpy.action import ActionClient

from bha_msgs.msg import ArmState, BellowsPressures
from ros_harness import NodeProcesses, Probe, node_env
from waiting import wait_until

pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def graph(tmp_path_factory, module_domain_id):
    tmp = tmp_path_factory.mktemp("end_effector")
    nodes = NodeProcesses(module_domain_id, tmp)
    nodes.run("simulator", "-p", "model:=full", "-p", "publish_clock:=true")
    nodes.run("pressure_command", "-p", "use_sim_time:=true")
    nodes.run("controller", "-p", "use_sim_time:=true", "-p", "feedback:=truth")
    probe = Probe(module_domain_id)
    probe.subscribe(ArmState, "/bha/arm_state", depth=20)
    probe.subscribe(BellowsPressures, "/bha/pressure_setpoint", depth=500)
    client = ActionClient(probe.node, GripperCommand, "/bha/gripper_cmd")
    try:
        wait_until(lambda: client.server_is_ready() and probe.messages("/bha/arm_state"), 120, "the suite up")
        yield module_domain_id, nodes, probe, client
    finally:
        probe.close()
        for name in ("controller", "pressure_command", "simulator"):
            assert nodes.stop_node(name) == 0, nodes.log(name)


def _joint(probe, name: str) -> float:
    state = probe.last("/bha/arm_state")
    return dict(zip(state.joint_names, state.joint_positions))[name]


def _bha(domain: int, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "bha_ros", *args], env=node_env(domain), capture_output=True,
                          text=True, timeout=300)


def test_bha_gripper_succeeds_only_once_the_opening_is_there(graph):
    domain, _, probe, _ = graph
    run = _bha(domain, "gripper", "0.03")
    assert run.returncode == 0, run.stdout + run.stderr
    last = run.stdout.strip().splitlines()[-1]
    assert last.startswith("succeeded: reached, opening ") and run.stdout.startswith("opening "), run.stdout
    # Reached: within the controller's gripper_tolerance (1 mm) of the target, as measured.
    assert float(last.split("opening ")[1].split(" mm")[0]) == pytest.approx(30.0, abs=1.0)
    assert _joint(probe, "gripper") == pytest.approx(0.03, abs=1.5e-3)
    # Held as an end-effector-only set-point under the controller's name, the bellows untouched.
    held = [m for m in probe.messages("/bha/pressure_setpoint") if m.source == "controller"]
    assert held and all(list(m.names) == ["gripper"] for m in held)


def test_bha_rotate_succeeds_only_once_the_angle_is_there(graph):
    domain, _, probe, _ = graph
    run = _bha(domain, "rotate", "45")
    assert run.returncode == 0, run.stdout + run.stderr
    assert "succeeded: angle 4" in run.stdout and "(reached)" in run.stdout
    assert math.degrees(_joint(probe, "rotation")) == pytest.approx(45.0, abs=1.5)
    # The gripper keeps its hold while the rotation moves: both channels in one set-point.
    last = next(m for m in reversed(probe.messages("/bha/pressure_setpoint")) if m.source == "controller")
    assert sorted(last.names) == ["gripper", "rotation"]


@pytest.mark.parametrize("args, message", [
    (("gripper", "0.2"), "bha: error: POSITION: gripper opening 0.2 m not allowed: must be 0 to 0.08 m"),
    (("gripper", "wide"), "bha: error: POSITION: 'wide' not allowed: open, close or an opening in m"),
    (("gripper", "open", "--max-effort", "-3"), "bha: error: --max-effort: -3.0 N not allowed"),
    (("rotate", "200"), "bha: error: ANGLE: 200 deg not allowed: must be 0 to 90.0002 deg"),
])
def test_a_target_out_of_range_is_a_one_line_error_and_nothing_is_sent(graph, args, message):
    domain, _, probe, _ = graph
    before = _held(probe)
    run = _bha(domain, *args)
    assert run.returncode == 2 and run.stderr.strip().startswith(message), run.stderr
    assert len(run.stderr.strip().splitlines()) == 1
    assert _held(probe) == before


def _held(probe) -> dict[str, float]:
    """The end-effector channels the controller holds now (its newest set-point's)."""
    newest = [m for m in probe.messages("/bha/pressure_setpoint") if m.source == "controller"][-1:]
    return {n: p for m in newest for n, p in zip(m.names, m.pressures)}


def test_a_gripper_goal_out_of_range_sent_directly_is_aborted_and_changes_nothing(graph):
    _, _, probe, client = graph
    before = _joint(probe, "gripper")
    goal = GripperCommand.Goal()
    goal.command.position = 0.5
    sent = client.send_goal_async(goal)
    wait_until(sent.done, 30, "the goal's response")
    result = sent.result().get_result_async()
    wait_until(result.done, 30, "the goal's result")
    assert result.result().status == GoalStatus.STATUS_ABORTED
    r = result.result().result
    assert not r.reached_goal and not r.stalled and math.isnan(r.effort)
    assert r.position == pytest.approx(before, abs=1e-3)


@pytest.fixture
def graph_with_object(tmp_path, ros_domain_id):
    """The arm at rest (vented) with a 30 mm wide, 100 g object at its gripper's tool centre."""
    import numpy as np

    from bha_ros.model.build import build_model

    at = build_model("config/arm.yaml").static(np.zeros(6)).gripper_pose[:3]  # the tool centre at rest
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.run("simulator", "-p", "model:=full", "-p", "publish_clock:=true", "-p", "object.enabled:=true",
              "-p", f"object.position:=[{at[0]:.6f}, {at[1]:.6f}, {at[2]:.6f}]", "-p", "object.width:=0.03",
              "-p", "object.mass:=0.1")
    nodes.run("pressure_command", "-p", "use_sim_time:=true")
    nodes.run("controller", "-p", "use_sim_time:=true", "-p", "feedback:=truth")
    probe = Probe(ros_domain_id)
    probe.subscribe(ArmState, "/bha/arm_state", depth=20)
    client = ActionClient(probe.node, GripperCommand, "/bha/gripper_cmd")
    try:
        wait_until(lambda: client.server_is_ready() and probe.messages("/bha/arm_state"), 120, "the suite up")
        yield ros_domain_id, nodes, probe
    finally:
        probe.close()
        for name in ("controller", "pressure_command", "simulator"):
            assert nodes.stop_node(name) == 0, nodes.log(name)


def test_closing_on_an_object_ends_stalled_at_its_width_and_holds_it(graph_with_object):
    domain, nodes, probe = graph_with_object
    run = _bha(domain, "gripper", "close")
    assert run.returncode == 0, run.stdout + run.stderr
    assert "succeeded: stalled, opening 3" in run.stdout, run.stdout
    assert _joint(probe, "gripper") == pytest.approx(0.03, abs=1e-3)
    wait_until(lambda: "object held (0.1 kg)" in nodes.log("simulator"), 10, "the simulator holding the object")


def test_a_value_the_gateway_refuses_ends_the_goal_at_once_with_its_reason(tmp_path, ros_domain_id):
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.run("simulator", "-p", "model:=full", "-p", "publish_clock:=true")
    nodes.run("pressure_command", "-p", "use_sim_time:=true", "-p", "max_pressure_rotation:=50000.0")
    nodes.run("controller", "-p", "use_sim_time:=true", "-p", "feedback:=truth")
    probe = Probe(ros_domain_id)
    client = ActionClient(probe.node, GripperCommand, "/bha/gripper_cmd")
    try:
        wait_until(client.server_is_ready, 120, "the controller's actions")
        run = _bha(ros_domain_id, "rotate", "45")  # 0.75 bar on the rotation channel, above its 0.5 bar
        assert run.returncode == 1, run.stdout + run.stderr
        last = run.stdout.strip().splitlines()[-1]
        assert last.startswith("aborted: ") and "the gateway refused the rotation set-point: rotation = " in last
        assert "above max_pressure" in last
        assert float(last.split(" after ")[1].split(" s ")[0]) < 2.0  # at once, not at the timeout
    finally:
        probe.close()
        for name in ("controller", "pressure_command", "simulator"):
            assert nodes.stop_node(name) == 0, nodes.log(name)
