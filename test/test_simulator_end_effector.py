"""The simulator with the full model's end effector, over DDS: eight channels on `pressure`,
the joints on arm_state and joint_states, the end effector's frames on /tf matching the URDF's
links and joints, and a scene object caught by the closing gripper (stalled at its width, the
payload on the model), carried, and released when the gripper opens."""
from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from test_viewers import urdf_tree
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from bha_msgs.msg import ArmState, BellowsPressures, BoardSensors
from bha_ros.model.build import build_model
from bha_ros.model.full.rotations import quaternion_to_matrix
from bha_ros.names import CHANNEL_NAMES
from bha_ros.nodes.viewer_topics import ROBOT_DESCRIPTION_QOS
from ros_harness import NodeProcesses, Probe
from waiting import wait_until

pytestmark = pytest.mark.ros
WIDTH_M = 0.03
EE_FRAMES = {"bha_rotation_body", "bha_gripper", "bha_gripper_left_finger", "bha_gripper_right_finger"}


def _object_held(probe) -> str | None:
    for msg in reversed(probe.messages("/diagnostics")):
        for status in msg.status:
            if status.name.endswith("simulator"):
                return {kv.key: kv.value for kv in status.values}.get("object_held")
    return None


def _object_yaw(probe) -> float:
    """The object's turn about the base's z, rad (the arm hangs nearly straight)."""
    obj = next(t for msg in reversed(probe.messages("/tf")) for t in msg.transforms
               if t.child_frame_id == "bha_object")
    q = obj.transform.rotation
    r = quaternion_to_matrix(np.array([q.x, q.y, q.z, q.w]))
    return float(np.arctan2(r[1, 0], r[0, 0]))


def _tf_frames(probe) -> dict[str, str]:
    edges = {}
    for msg in probe.messages("/tf")[-20:]:
        edges.update({t.child_frame_id: t.header.frame_id for t in msg.transforms})
    return edges


def test_joints_frames_and_a_grasped_object(ros_domain_id, tmp_path):
    model = build_model("config/arm.yaml")
    ee = model.params.end_effector
    tool = model.static(np.zeros(6)).gripper_pose    # where the vented arm settles under gravity
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.run("simulator", "-p", "model:=full", "-p", "object.enabled:=true",
              "-p", f"object.position:=[{tool[0]:.6f}, {tool[1]:.6f}, {tool[2] + 0.004:.6f}]",
              "-p", f"object.width:={WIDTH_M}", "-p", "object.mass:=0.1")
    probe = Probe(ros_domain_id)
    for msg_type, topic in ((ArmState, "/bha/arm_state"), (BellowsPressures, "/bha/pressure"),
                            (JointState, "/bha/joint_states"), (TFMessage, "/tf"), (MarkerArray, "/bha/markers"),
                            (DiagnosticArray, "/diagnostics"), (BoardSensors, "/bha/board_sensors")):
        probe.subscribe(msg_type, topic)
    description: list[String] = []
    probe.node.create_subscription(String, "/bha/robot_description", description.append, ROBOT_DESCRIPTION_QOS)
    command = probe.node.create_publisher(BellowsPressures, "/bha/sim/pressure_command", 10)
    try:
        wait_until(lambda: command.get_subscription_count() > 0 and probe.messages("/bha/arm_state")
                   and description and _object_held(probe) is not None, 120, "simulator up")
        state = probe.last("/bha/arm_state")
        assert list(state.joint_names) == ["rotation", "gripper"]
        assert np.allclose(state.joint_positions, [0.0, 0.08], atol=1e-6)       # vented: open
        assert list(probe.last("/bha/pressure").names) == list(CHANNEL_NAMES)
        joints = probe.last("/bha/joint_states")
        position = dict(zip(joints.name, joints.position))
        assert position["rotation"] == pytest.approx(0.0, abs=1e-6)
        assert position["gripper_left_finger"] == position["gripper_right_finger"] == pytest.approx(0.04)
        links, parent_of = urdf_tree(description[0].data)
        edges = _tf_frames(probe)
        assert EE_FRAMES <= set(links) and edges["bha_object"] == "bha_base"
        assert {child: edges[child] for child in parent_of} == parent_of
        assert _object_held(probe) == "False"

        # Close the gripper on the object: it stalls at its width and holds it.
        gripper_pa = ee.gripper_pressure_pa(0.0)
        command.publish(BellowsPressures(names=list(CHANNEL_NAMES), pressures=[0.0] * 7 + [gripper_pa]))
        wait_until(lambda: _object_held(probe) == "True", 30, "the object held")
        yaw_held, state_at_hold = _object_yaw(probe), probe.last("/bha/arm_state").joint_positions[0]
        # Turn the rotation section by 0.4 rad: the held object turns with it.
        rotation_pa = ee.rotation_pressure_pa(0.4)
        command.publish(BellowsPressures(names=list(CHANNEL_NAMES), pressures=[0.0] * 6 + [rotation_pa, gripper_pa]))
        wait_until(lambda: abs(probe.last("/bha/arm_state").joint_positions[0] - 0.4) < 0.005, 30, "rotation at 0.4")
        state = probe.last("/bha/arm_state")
        assert state.joint_positions[1] == pytest.approx(WIDTH_M, abs=0.6e-3)
        assert np.allclose(state.joint_pressures, [rotation_pa, gripper_pa], rtol=1e-3)
        board = probe.last("/bha/board_sensors")
        assert board.gripper_opening == pytest.approx(WIDTH_M, abs=1e-3)      # the foil pot, calibrated
        cube = next(m for m in probe.last("/bha/markers").markers if m.ns == "object")
        assert cube.color.g > cube.color.r                                   # green: held
        assert _object_yaw(probe) - yaw_held == pytest.approx(0.4 - state_at_hold, abs=0.02)

        # Open again: released, the opening passes the width.
        command.publish(BellowsPressures(names=list(CHANNEL_NAMES), pressures=[0.0] * 6 + [rotation_pa, 0.0]))
        wait_until(lambda: _object_held(probe) == "False", 30, "the object released")
        wait_until(lambda: probe.last("/bha/arm_state").joint_positions[1] > 0.05, 30, "the gripper open")
        assert "object held" in nodes.log("simulator") and "object released" in nodes.log("simulator")
    finally:
        probe.close()
        assert nodes.stop_node("simulator") == 0, nodes.log("simulator")
