"""pressure_command with the CAN backend against the valve-terminal emulator (virtual bus).

Both nodes run in this process (python-can's virtual bus is in-process); the expected
frames are worked out by hand from the protocol (docs/hardware.md), not by the codec.
"""
from __future__ import annotations

import threading
import uuid

import numpy as np
import pytest
import rclpy
from can_frames import assert_ends_with_vent_wait_stop
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from bha_msgs.msg import BellowsPressures
from bha_ros.can.channel_map import DEFAULT_CHANNEL_MAP, ChannelMap
from bha_ros.can.emulator import Fault, ValveTerminalEmulator
from bha_ros.can.settings import CanSettings
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES
from bha_ros.nodes.pressure_command import PressureCommandNode
from waiting import wait_until

pytestmark = pytest.mark.ros

REPLY_ID = 0x581

# Set-point 1.0, 0.5, 0.2, 0.0 | 1.2, 0.8 bar with the default channel map (channels 1..6;
# 7, 8 unmapped = 0). Packing (sign bit, 11-bit magnitude in mbar):
#   1000 = 0x3E8 -> b1 = 0x3E, b2 hi = 0x8 | 500 = 0x1F4 -> b2 lo = 0x1, b3 = 0xF4
#   200 = 0x0C8 -> b4 = 0x0C, b5 hi = 0x8   | 0 -> b5 lo = 0, b6 = 0x00
#   sum(3D 3E 81 F4 0C 80 00) = 636 = 0x27C -> b7 = 0xFF - 0x7C = 0x83
#   1200 = 0x4B0 -> b1 = 0x4B, b2 hi = 0    | 800 = 0x320 -> b2 lo = 0x3, b3 = 0x20
#   sum(3E 4B 03 20 00 00 00) = 172 = 0xAC -> b7 = 0x53
SETPOINT_BAR = [1.0, 0.5, 0.2, 0.0, 1.2, 0.8]
FRAME_1_4 = bytes.fromhex("3D3E81F40C800083")
FRAME_5_8 = bytes.fromhex("3E4B032000000053")
VENT_1_4 = bytes.fromhex("3D000000000000C2")  # 0xFF - 0x3D
VENT_5_8 = bytes.fromhex("3E000000000000C1")
STOP_CLOSED_LOOP = bytes([0x2F, 0xD0])  # simple frame [b0, 0xFF - b0], b0 = 0x2 | all (0xF)


@pytest.fixture
def can_graph(ros_domain_id):
    channel = f"bha-test-{uuid.uuid4().hex[:8]}"
    emulator = ValveTerminalEmulator(channel, reply_id=REPLY_ID, time_constant_s=0.02).start()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    overrides = [Parameter("backend", value="can"), Parameter("interface", value="virtual"),
                 Parameter("channel", value=channel), Parameter("reply_id", value=REPLY_ID),
                 Parameter("slew_rate", value=1e9), Parameter("poll_rate", value=50.0),
                 Parameter("watchdog_timeout", value=30.0), Parameter("autostart", value=True)]
    gateway = PressureCommandNode(context=context, namespace="bha", parameter_overrides=overrides)
    probe = rclpy.create_node("probe", context=context)
    readback, diags = [], []
    probe.create_subscription(BellowsPressures, "/bha/pressure", readback.append, 100)
    probe.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 100)
    pub = probe.create_publisher(BellowsPressures, "/bha/pressure_setpoint", 10)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(gateway)
    executor.add_node(probe)
    stop = threading.Event()
    thread = threading.Thread(target=lambda: [executor.spin_once(timeout_sec=0.02) for _ in iter(stop.is_set, True)],
                              daemon=True)
    thread.start()
    closed = {"done": False}

    def shutdown():
        if not closed["done"]:
            stop.set()
            thread.join(5)
            gateway.close()
            closed["done"] = True

    try:
        yield emulator, gateway, pub, readback, diags, shutdown
    finally:
        shutdown()
        executor.shutdown()
        gateway.destroy_node()
        probe.destroy_node()
        rclpy.shutdown(context=context)
        emulator.stop()


def _counter(diags, key):
    for msg in reversed(diags):
        for st in msg.status:
            if st.name.endswith("pressure_command"):
                values = {kv.key: kv.value for kv in st.values}
                if key in values:
                    return int(values[key])
    return 0


def test_closed_loop_started_and_exact_frames_on_the_wire(can_graph):
    emulator, _, pub, readback, _, _ = can_graph
    assert emulator.closed_loop
    pub.publish(BellowsPressures(pressures=[v * 1e5 for v in SETPOINT_BAR]))
    wait_until(lambda: FRAME_5_8 in emulator.requests, 10, "group set frames on the bus")
    frames = emulator.requests
    i = frames.index(FRAME_1_4)
    assert frames[i + 1] == FRAME_5_8
    # Read-back reaches the set-point through the emulated closed loop.
    expected = np.array(SETPOINT_BAR + [0.0, 0.0]) * 1e5
    wait_until(lambda: readback and np.allclose(readback[-1].pressures, expected, atol=150.0), 10,
               "read-back near the set-point")
    # Every channel the map wires, in full channel order (the default map wires all eight).
    assert list(readback[-1].names) == list(CHANNEL_NAMES)


# Rotation 0.7 bar, gripper 0.35 bar on channels 7 and 8, beside the bellows' 1.2 and 0.8 bar:
#   1200 = 0x4B0 -> b1 = 0x4B, b2 hi = 0    | 800 = 0x320 -> b2 lo = 0x3, b3 = 0x20
#   700 = 0x2BC -> b4 = 0x2B, b5 hi = 0xC   | 350 = 0x15E -> b5 lo = 0x1, b6 = 0x5E
#   sum(3E 4B 03 20 2B C1 5E) = 0x1F6 -> b7 = 0xFF - 0xF6 = 0x09
FRAME_5_8_END_EFFECTOR = bytes.fromhex("3E4B03202BC15E09")


def test_rotation_and_gripper_go_out_on_channels_7_and_8_and_the_bellows_keep_them(can_graph):
    emulator, gateway, pub, readback, _, _ = can_graph
    pub.publish(BellowsPressures(pressures=[v * 1e5 for v in SETPOINT_BAR]))
    wait_until(lambda: emulator.setpoints_mbar == EXPECTED_MBAR, 10, "the bellows on the terminal")
    pub.publish(BellowsPressures(names=["gripper", "rotation"], pressures=[0.35e5, 0.7e5]))
    wait_until(lambda: FRAME_5_8_END_EFFECTOR in emulator.requests, 10, "rotation and gripper on the bus")
    assert emulator.setpoints_mbar == EXPECTED_MBAR[:6] + [700, 350]
    wait_until(lambda: readback and np.allclose(readback[-1].pressures[6:], [0.7e5, 0.35e5], atol=150.0), 10,
               "their read-back on pressure")
    pub.publish(BellowsPressures(names=list(BELLOWS_NAMES), pressures=[0.0] * 6))  # the controller's kind
    wait_until(lambda: emulator.setpoints_mbar == [0] * 6 + [700, 350], 10, "bellows vented, end effector kept")


def test_timeouts_and_error_replies_counted(can_graph):
    emulator, _, _, _, diags, _ = can_graph
    wait_until(lambda: _counter(diags, "frames_sent") > 0, 10, "link counters in diagnostics")
    emulator.inject(Fault.DROP, count=2, command=None)
    wait_until(lambda: _counter(diags, "timeouts") >= 2, 10, "time-outs counted")
    emulator.inject(Fault.ERROR_REPLY, count=1)
    wait_until(lambda: _counter(diags, "error_replies") >= 1, 10, "error reply counted")
    emulator.inject(Fault.CORRUPT_CHECKSUM, count=1)
    wait_until(lambda: _counter(diags, "checksum_errors") >= 1, 10, "checksum error counted")


def test_vents_then_stops_closed_loop_on_shutdown(can_graph):
    emulator, _, pub, _, _, shutdown = can_graph
    pub.publish(BellowsPressures(pressures=[v * 1e5 for v in SETPOINT_BAR]))
    wait_until(lambda: FRAME_5_8 in emulator.requests, 10, "set-point on the bus")
    shutdown()
    frames = emulator.requests
    assert_ends_with_vent_wait_stop(frames)
    assert not emulator.closed_loop
    assert emulator.setpoints_mbar == [0] * 8


START_CLOSED_LOOP = bytes([0x1F, 0xE0])
EXPECTED_MBAR = [1000, 500, 200, 0, 1200, 800, 0, 0]


def _link_state(diags):
    for msg in reversed(diags):
        for st in msg.status:
            if st.name.endswith("pressure_command"):
                values = {kv.key: kv.value for kv in st.values}
                if "link_state" in values:
                    return values["link_state"], st.level, st.message
    return None, None, None


def test_vents_on_start_before_any_setpoint(can_graph):
    emulator = can_graph[0]
    assert emulator.requests[:3] == [START_CLOSED_LOOP, VENT_1_4, VENT_5_8]


def test_power_cycled_terminal_is_restarted_and_the_command_reapplied(can_graph):
    emulator, _, pub, _, diags, _ = can_graph
    pub.publish(BellowsPressures(pressures=[v * 1e5 for v in SETPOINT_BAR]))
    wait_until(lambda: emulator.setpoints_mbar == EXPECTED_MBAR, 10, "set-point on the terminal")
    emulator.power_cycle()
    # Found by the status poll (no new set-point is sent), restarted, vented, then the
    # gateway ramps its command back to the target (instantly at this test's slew rate).
    wait_until(lambda: _counter(diags, "link_restarts") >= 1, 15, "restart reported on /diagnostics")
    assert emulator.closed_loop
    wait_until(lambda: emulator.setpoints_mbar == EXPECTED_MBAR, 10, "command re-applied after the restart")
    wait_until(lambda: _link_state(diags)[0] == "running", 10, "link running again")


def test_silent_bus_does_not_hold_up_setpoints(can_graph):
    emulator, gateway, pub, _, diags, _ = can_graph
    emulator.silent = True
    accepted = gateway.gateway.validator.accepted
    # Each set-point is taken as soon as it arrives although every request times out.
    for i in range(20):
        pub.publish(BellowsPressures(pressures=[1000.0 * (i + 1)] * 6))
        wait_until(lambda i=i: gateway.gateway.validator.accepted == accepted + i + 1, 10, f"set-point {i + 1} taken")
    wait_until(lambda: _link_state(diags)[0] == "no_reply", 10, "silence reported")
    state, level, message = _link_state(diags)
    assert level == b"\x01" or level == 1, (level, message)  # WARN
    assert "not answering" in message
    emulator.silent = False
    expected = [200] * 6 + [0, 0]  # the last set-point, 20 000 Pa, reaches the terminal
    wait_until(lambda: emulator.setpoints_mbar == expected, 15, "current command applied after the silence")


def test_vent_on_a_link_that_does_not_answer_says_so_and_goes_out_when_it_does(can_graph):
    from std_srvs.srv import Trigger

    emulator, gateway, pub, _, diags, _ = can_graph
    pub.publish(BellowsPressures(pressures=[v * 1e5 for v in SETPOINT_BAR]))
    wait_until(lambda: emulator.setpoints_mbar == EXPECTED_MBAR, 10, "set-point on the terminal")
    wait_until(lambda: gateway.backend._last_mbar is not None and max(gateway.backend._last_mbar) >= 1100, 10,
               "the read-back of the set-point")
    emulator.silent = True
    wait_until(lambda: gateway.backend.link.status().state.value != "running", 15, "the link losing the terminal")
    reply = gateway._on_vent(Trigger.Request(), Trigger.Response())
    assert not reply.success, reply.message
    assert "vent queued, applied as soon as the terminal answers" in reply.message
    assert "terminal last read at max 1" in reply.message  # 1.2 bar channel, read back near 1200 mbar
    assert emulator.setpoints_mbar == EXPECTED_MBAR
    emulator.silent = False
    wait_until(lambda: emulator.setpoints_mbar == [0] * 8, 15, "the queued vent on the terminal")


def test_an_unmapped_gripper_is_refused_with_its_reason_and_reads_back_seven(ros_domain_id):
    from dataclasses import replace

    from bha_msgs.msg import SetpointStatus

    channel = f"bha-test-{uuid.uuid4().hex[:8]}"
    emulator = ValveTerminalEmulator(channel, reply_id=REPLY_ID, time_constant_s=0.0).start()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    no_gripper = ChannelMap({n: c for n, c in DEFAULT_CHANNEL_MAP.items() if n != "gripper"})
    overrides = [Parameter("backend", value="can"), Parameter("interface", value="virtual"),
                 Parameter("channel", value=channel), Parameter("reply_id", value=REPLY_ID),
                 Parameter("slew_rate", value=1e9), Parameter("watchdog_timeout", value=30.0),
                 Parameter("autostart", value=True)]
    gateway = PressureCommandNode(backend_settings=replace(CanSettings(), channel_map=no_gripper), context=context,
                                  namespace="bha", parameter_overrides=overrides)
    probe = rclpy.create_node("probe", context=context)
    readback, verdicts = [], []
    probe.create_subscription(BellowsPressures, "/bha/pressure", readback.append, 100)
    probe.create_subscription(SetpointStatus, "/bha/setpoint_status", verdicts.append, 100)
    pub = probe.create_publisher(BellowsPressures, "/bha/pressure_setpoint", 10)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(gateway)
    executor.add_node(probe)

    def spin_until(done, what):
        wait_until(lambda: executor.spin_once(timeout_sec=0.02) or done(), 15, what)

    try:
        spin_until(lambda: pub.get_subscription_count() > 0, "the gateway subscribed")
        pub.publish(BellowsPressures(names=["gripper"], pressures=[0.3e5]))
        spin_until(lambda: verdicts, "the verdict")
        assert not verdicts[-1].accepted and verdicts[-1].reason == "unwired"
        assert "gripper = 30000 Pa: channel 'gripper' is not wired" in verdicts[-1].message
        pub.publish(BellowsPressures(pressures=[0.2e5] * 6 + [0.1e5, 0.0]))  # 0 Pa on it is fine
        spin_until(lambda: emulator.setpoints_mbar == [200] * 6 + [100, 0], "the accepted set-point on the terminal")
        spin_until(lambda: readback, "the read-back")
        assert list(readback[-1].names) == list(CHANNEL_NAMES[:7])
    finally:
        gateway.close()
        executor.shutdown()
        gateway.destroy_node()
        probe.destroy_node()
        rclpy.shutdown(context=context)
        emulator.stop()
