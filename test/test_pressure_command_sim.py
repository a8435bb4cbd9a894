"""pressure_command (sim backend) as a separate process over DDS: validation, slew, watchdog."""
from __future__ import annotations

import numpy as np
import pytest

from ros_harness import NodeProcesses, Probe
from waiting import wait_until

pytestmark = pytest.mark.ros

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

from bha_msgs.msg import BellowsPressures  # noqa: E402
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES  # noqa: E402

NAMES = list(BELLOWS_NAMES)


@pytest.fixture
def gateway(request, ros_domain_id, tmp_path):
    # The watchdog time-out, s: long unless a test is about the watchdog (a loaded
    # machine must not vent between a set-point and the check that follows it).
    watchdog_s = getattr(request, "param", 30.0)
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.run("pressure_command", "-p", f"watchdog_timeout:={watchdog_s}", "-p", "slew_rate:=1000000.0")
    probe = Probe(ros_domain_id)
    probe.subscribe(BellowsPressures, "/bha/sim/pressure_command")
    probe.subscribe(DiagnosticArray, "/diagnostics")
    pub = probe.node.create_publisher(BellowsPressures, "/bha/pressure_setpoint", 10)
    try:
        wait_until(lambda: pub.get_subscription_count() > 0, 20, "pressure_command to subscribe")
        wait_until(lambda: probe.messages("/bha/sim/pressure_command"), 20, "first (keep-alive) command")
        yield probe, pub, nodes
    finally:
        probe.close()
        code = nodes.stop_node("pressure_command")
        assert code == 0, nodes.log("pressure_command")


def _send(pub, pressures, names=()):
    pub.publish(BellowsPressures(names=list(names), pressures=[float(v) for v in pressures]))


def _stamped(probe, pub, pressures) -> BellowsPressures:
    """Publish a full set-point stamped with the probe's clock now; return it."""
    msg = BellowsPressures(header=Header(stamp=probe.node.get_clock().now().to_msg()),
                           pressures=[float(v) for v in pressures])
    pub.publish(msg)
    return msg


def _last_command(probe, names=NAMES):
    """The last forwarded command of `names` (default the bellows), Pa; NaN before the first."""
    msg = probe.last("/bha/sim/pressure_command")
    if msg is None:
        return np.full(len(names), np.nan)
    by_name = dict(zip(msg.names, msg.pressures))
    return np.array([by_name[n] for n in names])


def _diag_value(probe, key):
    for msg in reversed(probe.messages("/diagnostics")):
        for st in msg.status:
            if st.name.endswith("pressure_command"):
                return {kv.key: kv.value for kv in st.values}.get(key)
    return None


def test_valid_setpoint_is_slew_limited_then_reached(gateway):
    probe, pub, _ = gateway
    target = np.array([1.0, 0.5, 0.2, 0.0, 1.2, 0.8]) * 1e5
    probe.clear("/bha/sim/pressure_command")
    _send(pub, target)
    wait_until(lambda: probe.messages("/bha/sim/pressure_command")
               and np.allclose(_last_command(probe), target), 15, "command to reach the set-point")
    seen = [np.array(m.pressures) for m in probe.messages("/bha/sim/pressure_command")]
    # 1.2 bar at 1e6 Pa/s takes 0.12 s at 100 Hz: several intermediate commands, each step
    # at most rate * period (with slack for timer jitter: one period late at most doubles it).
    assert len(seen) >= 5
    steps = np.abs(np.diff(np.array(seen), axis=0)).max()
    assert steps <= 1e6 * 0.02 + 1.0


def test_named_setpoint_in_any_order(gateway):
    probe, pub, _ = gateway
    values = {"s2_b3": 30000.0, "s1_b1": 10000.0, "s1_b2": 0.0, "s1_b3": 5000.0, "s2_b1": 0.0, "s2_b2": 20000.0}
    _send(pub, values.values(), values.keys())
    expected = np.array([values[n] for n in NAMES])
    wait_until(lambda: np.allclose(_last_command(probe), expected), 15, "named set-point applied")


@pytest.mark.parametrize("bad", [
    ([np.nan, 0, 0, 0, 0, 0], ()),
    ([-1.0, 0, 0, 0, 0, 0], ()),
    ([150001.0, 0, 0, 0, 0, 0], ()),
    ([1000.0] * 5, ()),
    ([1000.0] * 6, ["s1_b1", "s1_b2", "s1_b3", "s2_b1", "s2_b2", "nope"]),
])
def test_invalid_setpoints_rejected_last_valid_kept(gateway, bad):
    probe, pub, _ = gateway
    good = np.full(6, 20000.0)
    _send(pub, good)
    wait_until(lambda: np.allclose(_last_command(probe), good), 15, "valid set-point applied")
    before = int(_diag_value(probe, "rejected") or 0)
    _send(pub, *bad)
    wait_until(lambda: int(_diag_value(probe, "rejected") or 0) > before, 5, "rejection counted in diagnostics")
    assert np.allclose(_last_command(probe), good)


def test_a_flood_of_bad_setpoints_logs_the_first_then_summaries(gateway):
    import time

    probe, pub, nodes = gateway
    before = int(_diag_value(probe, "rejected_not_finite") or 0)
    start = time.monotonic()
    for _ in range(200):  # a 100 Hz bad publisher for 2 s
        _send(pub, [np.nan, 0, 0, 0, 0, 0])
        time.sleep(0.01)  # pacing the publisher, not a synchronisation
    _send(pub, [-1.0, 0, 0, 0, 0, 0])  # a new reason, after the flood (DDS keeps the order)
    wait_until(lambda: int(_diag_value(probe, "rejected_negative") or 0) == 1, 15, "the last rejection counted")
    elapsed = time.monotonic() - start
    flooded = int(_diag_value(probe, "rejected_not_finite") or 0) - before
    assert flooded >= 100  # the flood arrived (a loaded machine may drop some of the depth-10 queue)
    lines = [line for line in nodes.log("pressure_command").splitlines() if "not_finite" in line]
    # The first in full, then at most one summary per 5 s period.
    assert "set-point rejected (not_finite)" in lines[0] and "more in the last" not in lines[0]
    assert len(lines) <= 1 + int(elapsed / 5.0) + 1, lines
    negative = [line for line in nodes.log("pressure_command").splitlines() if "(negative)" in line]
    assert len(negative) == 1, negative


WATCHDOG_S = 0.6
# How much later than WATCHDOG_S after the set-point's stamp the first vented command may be
# stamped: the set-point's delivery to the gateway, one output period (10 ms) and the timer's
# lateness on a loaded 2-core machine (measured: 5 to 15 ms). A watchdog 1.7 times too slow
# fails, and so does one that trips early.
WATCHDOG_MARGIN_S = 0.4


def _stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


@pytest.mark.parametrize("gateway", [WATCHDOG_S], indirect=True)
def test_watchdog_vents_its_time_out_after_the_last_setpoint(gateway):
    probe, pub, _ = gateway
    good = np.full(6, 40000.0)
    # Stamped now by the probe's clock, the system clock the gateway stamps its commands with:
    # the gateway receives it no earlier, so its watchdog cannot trip before sent_s + WATCHDOG_S.
    sent_s = _stamp_s(_stamped(probe, pub, good))
    wait_until(lambda: np.allclose(_last_command(probe), good), 15, "set-point applied")
    # Nothing more is sent: the watchdog vents (slew-limited to 0).
    wait_until(lambda: np.allclose(_last_command(probe), 0.0), 15, "watchdog to vent")
    commands = probe.messages("/bha/sim/pressure_command")
    applied = next(i for i, m in enumerate(commands) if np.allclose(m.pressures[:6], good))
    vented = next(m for m in commands[applied:] if np.all(np.array(m.pressures[:6]) < good))
    trip_s = _stamp_s(vented) - sent_s
    print(f"first vented command {trip_s:.3f} s after the set-point's stamp (watchdog {WATCHDOG_S} s)")
    assert WATCHDOG_S <= trip_s <= WATCHDOG_S + WATCHDOG_MARGIN_S, f"vented {trip_s:.3f} s after the set-point"
    wait_until(lambda: (_diag_value(probe, "watchdog_trips") or "0") == "1", 5, "one trip counted")


def test_bha_send_reaches_the_gateway(gateway, ros_domain_id):
    import subprocess
    import sys

    from ros_harness import node_env

    probe = gateway[0]  # the fixture's domain is this test's ros_domain_id
    out = subprocess.run([sys.executable, "-m", "bha_ros", "send", "--bar", "0.5", "0", "0", "0", "0.25", "0"],
                         env=node_env(ros_domain_id), capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    expected = np.array([0.5, 0, 0, 0, 0.25, 0]) * 1e5
    wait_until(lambda: np.allclose(_last_command(probe), expected), 15, "the sent set-point forwarded")


def test_bha_send_refuses_bad_values_before_sending():
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "bha_ros", "send", "--bar", "2.0", "0", "0", "0", "0", "0"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    # The gateway's own validation, in one line naming the channel and the limit.
    assert out.stderr.strip() == ("bha: error: --bar/--names refused: s1_b1 = 200000 Pa: above max_pressure "
                                  "150000 Pa (allowed: 0 to 1.5 bar per channel)")


@pytest.mark.parametrize("offset_s, counter", [(-3600.0, "rejected_stale"), (3600.0, "rejected_from_future")])
def test_stale_or_future_stamped_setpoint_rejected(gateway, offset_s, counter):
    probe, pub, _ = gateway
    good = np.full(6, 20000.0)
    _send(pub, good)  # stamp 0: taken as now
    wait_until(lambda: np.allclose(_last_command(probe), good), 15, "unstamped set-point applied")
    msg = BellowsPressures(pressures=[50000.0] * 6)
    now_ns = probe.node.get_clock().now().nanoseconds + int(offset_s * 1e9)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now_ns, 1_000_000_000)
    pub.publish(msg)
    wait_until(lambda: int(_diag_value(probe, counter) or 0) >= 1, 10, f"{counter} counted")
    assert np.allclose(_last_command(probe), good)


def _set_param(probe, name, value):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    return probe.call(SetParameters, "/bha/pressure_command/set_parameters", request).results[0]


def test_watchdog_timeout_changed_at_run_time(gateway):
    probe, pub, _ = gateway  # started with a 30 s time-out
    result = _set_param(probe, "watchdog_timeout", 0.5)
    assert result.successful, result.reason
    good = np.full(6, 40000.0)
    _send(pub, good)
    wait_until(lambda: np.allclose(_last_command(probe), good), 15, "set-point applied")
    wait_until(lambda: np.allclose(_last_command(probe), 0.0), 15, "the shortened watchdog to vent")
    # The other limits stay fixed while running.
    refused = _set_param(probe, "max_pressure", 100000.0)
    assert not refused.successful
    assert not _set_param(probe, "watchdog_timeout", 100.0).successful  # outside 0.01 .. 60


@pytest.mark.parametrize("extra,message", [
    (["--hold", "-1"], "--hold: -1.0 not allowed: seconds >= 0 (0 = one message, inf = until Ctrl-C)"),
    (["--hold", "nan"], "--hold: nan not allowed"),
    (["--rate", "0.5"], "--rate: 0.5 not allowed: must be within 1..1000 Hz"),
    (["--rate", "inf"], "--rate: inf not allowed"),
])
def test_bha_send_refuses_bad_timing_before_sending(extra, message, capsys):
    from bha_ros.cli import main as bha

    assert bha(["send", "--bar", "1", "0", "0", "0", "0", "0", *extra]) == 2
    assert capsys.readouterr().err.startswith(f"bha: error: {message}")


def test_the_command_names_all_eight_and_an_end_effector_setpoint_keeps_the_bellows(gateway):
    probe, pub, _ = gateway
    bellows = np.full(6, 20000.0)
    _send(pub, bellows)
    wait_until(lambda: np.allclose(_last_command(probe), bellows), 15, "bellows set-point applied")
    assert list(probe.last("/bha/sim/pressure_command").names) == list(CHANNEL_NAMES)
    _send(pub, [30000.0, 10000.0], ["gripper", "rotation"])
    expected = np.concatenate([bellows, [10000.0, 30000.0]])
    wait_until(lambda: np.allclose(_last_command(probe, CHANNEL_NAMES), expected), 15, "rotation and gripper applied")
    # The controller's kind of set-point, six bellows by name, leaves the end effector where it is.
    _send(pub, np.full(6, 5000.0), NAMES)
    expected[:6] = 5000.0
    wait_until(lambda: np.allclose(_last_command(probe, CHANNEL_NAMES), expected), 15, "bellows changed alone")
    before = int(_diag_value(probe, "rejected_missing_name") or 0)
    _send(pub, [0.0, 0.0], ["s1_b1", "gripper"])  # some bellows: refused, nothing changes
    wait_until(lambda: int(_diag_value(probe, "rejected_missing_name") or 0) > before, 10, "partial bellows refused")
    assert np.allclose(_last_command(probe, CHANNEL_NAMES), expected)


def test_bha_send_takes_rotation_and_gripper_and_eight_values(gateway, ros_domain_id):
    import subprocess
    import sys

    from ros_harness import node_env

    probe = gateway[0]

    def send(*argv):
        out = subprocess.run([sys.executable, "-m", "bha_ros", "send", *argv], env=node_env(ros_domain_id),
                             capture_output=True, text=True, timeout=60)
        assert out.returncode == 0, out.stderr
        return out.stderr

    eight = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]
    err = send("--bar", *map(str, eight))
    assert "accepted: " + ", ".join(f"{n} {v:g} bar" for n, v in zip(CHANNEL_NAMES, eight)) in err
    wait_until(lambda: np.allclose(_last_command(probe, CHANNEL_NAMES), np.array(eight) * 1e5), 15, "eight applied")
    err = send("--bar", "0.3", "0.2", "--names", "rotation,gripper")
    assert ", ".join(f"{n} kept" for n in NAMES) + ", rotation 0.3 bar, gripper 0.2 bar" in err
    expected = np.array(eight[:6] + [0.3, 0.2]) * 1e5
    wait_until(lambda: np.allclose(_last_command(probe, CHANNEL_NAMES), expected), 15, "rotation and gripper sent")


@pytest.mark.parametrize("argv, message", [
    (["--bar", "0.3", "--names", "wrist"], "unknown channel 'wrist'; known: s1_b1"),
    (["--bar", "0.3", "0.3", "--names", "s1_b1,gripper"], "s1_b2, s1_b3, s2_b1, s2_b2, s2_b3 missing"),
    (["--bar", "0.3", "--names", "gripper,"], "--names 'gripper,': an empty name"),
    (["--bar", *["0.1"] * 7], "7 pressures without names; bellows order needs 6"),
    (["--bar", "2", "--names", "gripper"], "gripper = 200000 Pa: above max_pressure 150000 Pa"),
])
def test_bha_send_refuses_bad_end_effector_setpoints_before_sending(argv, message, capsys):
    from bha_ros.cli import main as bha

    assert bha(["send", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("bha: error: ") and message in err and len(err.strip().splitlines()) == 1, err
