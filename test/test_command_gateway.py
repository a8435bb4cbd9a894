"""The gateway state machine without DDS: every transition (set-point, refusal, stamp age,
enable/disable, vent, watchdog vent and hold, keep-alive vs change forwarding, restart of the
output), with time passed in."""
import numpy as np
import pytest

from bha_ros.command.gateway import Gateway, GatewayConfig, NoticeLevel
from bha_ros.command.validate import Rejection, RejectReason
from bha_ros.command.watchdog import WatchdogAction
from bha_ros.errors import BhaError
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES

FAST = 1e9  # Pa/s: the slew limit out of the way where a test is not about it
T0 = 1000.0


def make(**kw):
    kw.setdefault("slew_rate_pa_per_s", FAST)
    return Gateway(GatewayConfig(channel_names=BELLOWS_NAMES, **kw), T0)


def full(value):
    return [float(value)] * len(BELLOWS_NAMES)


def test_starts_vented_and_forwards_the_first_command_once():
    gw = make()
    np.testing.assert_array_equal(gw.tick(T0), np.zeros(6))
    assert gw.tick(T0 + 0.01) is None  # unchanged, no keep-alive configured


def test_accepted_setpoint_becomes_the_command():
    gw = make()
    gw.tick(T0)
    result = gw.on_setpoint([], full(20_000), 0.0, T0 + 0.1)
    np.testing.assert_array_equal(result, full(20_000))
    np.testing.assert_array_equal(gw.tick(T0 + 0.1), full(20_000))
    assert gw.validator.accepted == 1


def test_named_setpoint_is_reordered_to_channel_order():
    gw = make()
    names = list(reversed(BELLOWS_NAMES))
    gw.on_setpoint(names, [6.0, 5.0, 4.0, 3.0, 2.0, 1.0], 0.0, T0)
    np.testing.assert_array_equal(gw.tick(T0 + 0.001), [1.0, 2.0, 3.0, 4.0, 5.0, 6.0])


def test_invalid_setpoint_refused_last_valid_kept():
    gw = make()
    gw.on_setpoint([], full(20_000), 0.0, T0)
    gw.tick(T0 + 0.001)
    result = gw.on_setpoint([], full(150_001), 0.0, T0 + 0.01)
    assert isinstance(result, Rejection) and result.reason is RejectReason.ABOVE_MAX
    assert gw.tick(T0 + 0.02) is None
    np.testing.assert_array_equal(gw.command_pa, full(20_000))
    assert gw.counters(T0)["rejected_above_max"] == 1


def test_max_pressure_below_hardware_is_the_limit():
    gw = make(max_pressure_pa=50_000.0)
    assert isinstance(gw.on_setpoint([], full(50_001), 0.0, T0), Rejection)
    assert not isinstance(gw.on_setpoint([], full(50_000), 0.0, T0), Rejection)


def test_command_is_slew_limited():
    gw = make(slew_rate_pa_per_s=1e6)
    gw.tick(T0)
    gw.on_setpoint([], full(100_000), 0.0, T0)
    np.testing.assert_allclose(gw.tick(T0 + 0.01), full(10_000))
    np.testing.assert_allclose(gw.tick(T0 + 0.05), full(50_000))
    np.testing.assert_array_equal(gw.tick(T0 + 0.2), full(100_000))


def test_keepalive_resends_unchanged_command_at_its_period():
    gw = make(keepalive_period_s=0.5)
    assert gw.tick(T0) is not None
    assert gw.tick(T0 + 0.49) is None
    np.testing.assert_array_equal(gw.tick(T0 + 0.5), np.zeros(6))
    assert gw.tick(T0 + 0.6) is None


def test_change_is_forwarded_at_once_without_waiting_for_keepalive():
    gw = make(keepalive_period_s=10.0)
    gw.tick(T0)
    gw.on_setpoint([], full(1_000), 0.0, T0 + 0.01)
    np.testing.assert_array_equal(gw.tick(T0 + 0.01), full(1_000))


def test_vent_targets_zero_slew_limited_and_later_setpoints_are_accepted():
    gw = make(slew_rate_pa_per_s=1e6)
    gw.on_setpoint([], full(100_000), 0.0, T0)
    gw.tick(T0 + 1.0)
    gw.vent()
    np.testing.assert_allclose(gw.tick(T0 + 1.05), full(50_000))  # ramps down, no jump
    np.testing.assert_array_equal(gw.tick(T0 + 1.2), np.zeros(6))
    assert not isinstance(gw.on_setpoint([], full(1_000), 0.0, T0 + 1.3), Rejection)


def test_disable_vents_and_refuses_until_enabled():
    gw = make()
    gw.on_setpoint([], full(30_000), 0.0, T0)
    np.testing.assert_array_equal(gw.tick(T0 + 0.001), full(30_000))
    gw.enable(False)
    np.testing.assert_array_equal(gw.tick(T0 + 0.01), np.zeros(6))
    refused = gw.on_setpoint([], full(30_000), 0.0, T0 + 0.02)
    assert isinstance(refused, Rejection) and refused.reason is RejectReason.DISABLED
    assert gw.tick(T0 + 0.03) is None
    assert gw.counters(T0)["rejected_disabled"] == 1 and gw.counters(T0)["enabled"] == 0
    gw.enable(True)
    assert gw.tick(T0 + 0.04) is None  # enabling alone does not re-inflate
    gw.on_setpoint([], full(30_000), 0.0, T0 + 0.05)
    np.testing.assert_array_equal(gw.tick(T0 + 0.05), full(30_000))


def test_watchdog_vent_action():
    gw = make(watchdog_timeout_s=1.0, watchdog_action=WatchdogAction.VENT)
    gw.on_setpoint([], full(40_000), 0.0, T0)
    np.testing.assert_array_equal(gw.tick(T0 + 0.001), full(40_000))
    assert gw.tick(T0 + 1.0) is None  # exactly the time-out: not stale yet
    np.testing.assert_array_equal(gw.tick(T0 + 1.01), np.zeros(6))
    notices = [n for n in gw.take_notices() if not n.ownership]
    assert [n.level for n in notices] == [NoticeLevel.WARNING] and "venting" in notices[0].text
    assert gw.counters(T0 + 1.01)["watchdog_trips"] == 1
    # The next set-point clears the trip.
    gw.on_setpoint([], full(10_000), 0.0, T0 + 2.0)
    assert "cleared" in [n for n in gw.take_notices() if not n.ownership][0].text
    np.testing.assert_array_equal(gw.tick(T0 + 2.0), full(10_000))
    assert gw.counters(T0 + 2.0)["watchdog_tripped"] == 0


def test_watchdog_hold_action_keeps_the_last_command():
    gw = make(watchdog_timeout_s=1.0, watchdog_action=WatchdogAction.HOLD, keepalive_period_s=0.5)
    gw.on_setpoint([], full(40_000), 0.0, T0)
    np.testing.assert_array_equal(gw.tick(T0 + 0.001), full(40_000))
    held = gw.tick(T0 + 5.0)  # long after the time-out: keep-alive of the same command
    np.testing.assert_array_equal(held, full(40_000))
    assert gw.watchdog.tripped and gw.counters(T0 + 5.0)["watchdog_trips"] == 1
    assert [n for n in gw.take_notices() if not n.ownership] == []


def test_watchdog_not_armed_before_the_first_setpoint():
    gw = make(watchdog_timeout_s=0.1)
    gw.tick(T0)
    gw.tick(T0 + 100.0)
    assert not gw.watchdog.tripped


@pytest.mark.parametrize("stamp_offset_s, reason", [
    (-0.6, RejectReason.STALE),
    (-3600.0, RejectReason.STALE),
    (0.2, RejectReason.FROM_FUTURE),
    (3600.0, RejectReason.FROM_FUTURE),
])
def test_stale_or_future_setpoints_refused_with_reason_and_count(stamp_offset_s, reason):
    gw = make(max_setpoint_age_s=0.5)
    result = gw.on_setpoint([], full(20_000), T0 + stamp_offset_s, T0)
    assert isinstance(result, Rejection) and result.reason is reason
    assert gw.counters(T0)[f"rejected_{reason.value}"] == 1
    np.testing.assert_array_equal(gw.tick(T0), np.zeros(6))


@pytest.mark.parametrize("stamp_s", [T0 - 0.5, T0 - 0.1, T0, T0 + 0.09, 0.0])
def test_fresh_or_unstamped_setpoints_accepted(stamp_s):
    gw = make(max_setpoint_age_s=0.5)
    assert not isinstance(gw.on_setpoint([], full(20_000), stamp_s, T0), Rejection)


def test_epoch_stamp_on_a_running_clock_is_stale_but_age_check_can_be_off():
    # Stamp 1 ns after the epoch: stamped, and an hour-plus old.
    assert isinstance(make().on_setpoint([], full(1.0), 1e-9, T0), Rejection)
    assert not isinstance(make(max_setpoint_age_s=0.0).on_setpoint([], full(1.0), 1.0, T0), Rejection)


def test_clock_at_zero_cannot_judge_age():
    # Simulated time before the first /clock message: the gateway's clock reads 0.
    gw = Gateway(GatewayConfig(channel_names=BELLOWS_NAMES), 0.0)
    assert not isinstance(gw.on_setpoint([], full(1.0), 12.0, 0.0), Rejection)


def test_stale_setpoint_does_not_feed_the_watchdog():
    gw = make(watchdog_timeout_s=1.0)
    gw.on_setpoint([], full(40_000), 0.0, T0)
    gw.tick(T0 + 0.001)
    gw.on_setpoint([], full(40_000), T0 + 0.5, T0 + 1.5)  # 1 s old
    gw.on_setpoint([], full(40_000), T0 + 0.5, T0 + 1.0)  # fresh, feeds at T0 + 1
    assert gw.tick(T0 + 1.9) is None
    gw.on_setpoint([], full(40_000), T0, T0 + 2.5)  # stale: no feed
    np.testing.assert_array_equal(gw.tick(T0 + 2.5), np.zeros(6))


def test_restart_output_ramps_from_the_restarted_value_and_resends():
    gw = make(slew_rate_pa_per_s=1e6, watchdog_timeout_s=60.0)
    gw.on_setpoint([], full(100_000), 0.0, T0)
    gw.tick(T0 + 1.0)
    gw.restart_output(np.zeros(6), T0 + 2.0)
    np.testing.assert_allclose(gw.tick(T0 + 2.01), full(10_000))
    # Restarted at the command already held: forwarded again although unchanged.
    gw.tick(T0 + 3.0)
    gw.restart_output(full(100_000), T0 + 3.0)
    np.testing.assert_array_equal(gw.tick(T0 + 3.0), full(100_000))


@pytest.mark.parametrize("kw", [{"keepalive_period_s": 0.0}, {"max_setpoint_age_s": -1.0},
                                {"future_tolerance_s": -0.1}, {"max_pressure_pa": 150_001.0}])
def test_bad_configuration_refused(kw):
    with pytest.raises(BhaError):
        make(**kw)


def test_watchdog_timeout_changed_at_run_time_takes_effect_at_once():
    gw = make(watchdog_timeout_s=30.0)
    gw.on_setpoint([], full(40_000), 0.0, T0)
    gw.tick(T0 + 0.001)
    gw.set_watchdog_timeout(0.5)
    np.testing.assert_array_equal(gw.tick(T0 + 0.6), np.zeros(6))
    with pytest.raises(BhaError):
        gw.set_watchdog_timeout(0.0)
    assert gw.watchdog.timeout_s == 0.5


def test_inactive_gateway_refuses_and_forwards_nothing_until_activated():
    gw = Gateway(GatewayConfig(channel_names=BELLOWS_NAMES, slew_rate_pa_per_s=1e6), T0, active=False)
    refused = gw.on_setpoint([], full(10_000), 0.0, T0)
    assert isinstance(refused, Rejection) and refused.reason is RejectReason.INACTIVE
    assert gw.tick(T0 + 0.01) is None
    gw.activate(T0 + 1.0)
    np.testing.assert_array_equal(gw.tick(T0 + 1.0), np.zeros(6))  # first command: vented
    gw.on_setpoint([], full(100_000), 0.0, T0 + 1.0)
    np.testing.assert_allclose(gw.tick(T0 + 1.01), full(10_000))  # ramps from 0


def test_deactivate_vents_at_once_and_refuses():
    gw = make(slew_rate_pa_per_s=1e6)
    gw.on_setpoint([], full(100_000), 0.0, T0)
    gw.tick(T0 + 1.0)
    np.testing.assert_array_equal(gw.deactivate(T0 + 1.0), np.zeros(6))  # no ramp
    np.testing.assert_array_equal(gw.command_pa, np.zeros(6))
    assert gw.tick(T0 + 2.0) is None
    assert isinstance(gw.on_setpoint([], full(1.0), 0.0, T0 + 2.0), Rejection)
    assert gw.counters(T0 + 2.0)["active"] == 0


# --- the eight channels (bellows, rotation, gripper) ------------------------------------------
def make8(**kw):
    kw.setdefault("slew_rate_pa_per_s", FAST)
    return Gateway(GatewayConfig(channel_names=CHANNEL_NAMES, **kw), T0)


def test_a_bellows_setpoint_does_not_zero_the_gripper():
    gw = make8()
    gw.tick(T0)
    gw.on_setpoint(["gripper"], [40_000.0], 0.0, T0 + 0.01, source="bha_send")
    gw.on_setpoint(list(BELLOWS_NAMES), full(10_000), 0.0, T0 + 0.02, source="bha_send")
    gw.on_setpoint([], full(20_000), 0.0, T0 + 0.03, source="bha_send")  # six unnamed: the bellows
    np.testing.assert_array_equal(gw.tick(T0 + 0.04), full(20_000) + [0.0, 40_000.0])


def test_eight_unnamed_values_set_every_channel():
    gw = make8()
    values = [1_000.0 * (i + 1) for i in range(8)]
    np.testing.assert_array_equal(gw.on_setpoint([], values, 0.0, T0), values)
    np.testing.assert_array_equal(gw.tick(T0 + 0.01), values)


def test_partial_bellows_are_refused_and_change_nothing():
    gw = make8()
    gw.on_setpoint([], [5_000.0] * 8, 0.0, T0)
    result = gw.on_setpoint(["s1_b1", "rotation"], [1.0, 1.0], 0.0, T0 + 0.01)
    assert isinstance(result, Rejection) and result.reason is RejectReason.MISSING_NAME
    assert "s1_b2, s1_b3, s2_b1, s2_b2, s2_b3 missing" in result.message
    np.testing.assert_array_equal(gw.tick(T0 + 0.02), [5_000.0] * 8)


def test_the_end_effector_channels_are_slew_limited_like_the_bellows():
    dt = 1 / 64  # s, exact in binary: the ramp's steps land on whole pascal
    gw = make8(slew_rate_pa_per_s=64_000.0)  # 1000 Pa per step
    gw.tick(T0)
    gw.on_setpoint(["rotation", "gripper"], [50_000.0, 2_000.0], 0.0, T0)
    np.testing.assert_array_equal(gw.tick(T0 + dt), [0.0] * 6 + [1_000.0, 1_000.0])
    np.testing.assert_array_equal(gw.tick(T0 + 2 * dt), [0.0] * 6 + [2_000.0, 2_000.0])  # the gripper's target
    np.testing.assert_array_equal(gw.tick(T0 + 3 * dt), [0.0] * 6 + [3_000.0, 2_000.0])


def test_the_watchdog_vents_all_eight_and_the_next_bellows_setpoint_leaves_the_gripper_vented():
    gw = make8(watchdog_timeout_s=0.5)
    gw.on_setpoint([], [30_000.0] * 8, 0.0, T0)
    gw.tick(T0 + 0.01)
    np.testing.assert_array_equal(gw.tick(T0 + 0.6), np.zeros(8))
    gw.on_setpoint(list(BELLOWS_NAMES), full(10_000), 0.0, T0 + 0.7)
    np.testing.assert_array_equal(gw.tick(T0 + 0.71), full(10_000) + [0.0, 0.0])


@pytest.mark.parametrize("action", ["vent", "disable", "deactivate"])
def test_vent_disable_and_deactivate_zero_all_eight(action):
    gw = make8()
    gw.on_setpoint([], [30_000.0] * 8, 0.0, T0)
    gw.tick(T0 + 0.01)
    if action == "vent":
        gw.vent()
    elif action == "disable":
        gw.enable(False)
    else:
        np.testing.assert_array_equal(gw.deactivate(T0 + 0.02), np.zeros(8))
    np.testing.assert_array_equal(gw.target_pa, np.zeros(8))
    np.testing.assert_array_equal(gw.slew.update(gw.target_pa, T0 + 0.03), np.zeros(8))


def test_end_effector_setpoints_follow_the_one_owner_rule():
    gw = make8()
    gw.on_setpoint(list(BELLOWS_NAMES), full(10_000), 0.0, T0, source="controller")
    refused = gw.on_setpoint(["gripper"], [40_000.0], 0.0, T0 + 0.01, source="bha_send")
    assert isinstance(refused, Rejection) and refused.reason is RejectReason.NOT_OWNER
    taken = gw.on_setpoint(["gripper"], [40_000.0], 0.0, T0 + 0.02, source="bha_send", take_over=True)
    np.testing.assert_array_equal(taken, full(10_000) + [0.0, 40_000.0])


def test_end_effector_limits_are_their_own_and_capped_by_max_pressure():
    gw = make8(max_pressure_pa=100_000.0, channel_max_pressure_pa={"gripper": 60_000.0, "rotation": 120_000.0})
    assert gw.config.limits_pa()["gripper"] == 60_000.0
    assert gw.config.limits_pa()["rotation"] == 100_000.0  # the smaller of the two
    refused = gw.on_setpoint(["gripper"], [60_001.0], 0.0, T0)
    assert isinstance(refused, Rejection) and refused.reason is RejectReason.ABOVE_MAX
    refused = gw.on_setpoint(["rotation"], [100_001.0], 0.0, T0)
    assert isinstance(refused, Rejection) and refused.reason is RejectReason.ABOVE_MAX
    assert not isinstance(gw.on_setpoint(["gripper", "rotation"], [60_000.0, 100_000.0], 0.0, T0), Rejection)


@pytest.mark.parametrize("limits, match", [
    ({"wrist": 1e5}, "max_pressure of channel 'wrist': not a channel"),
    ({"gripper": 2e5}, "gripper: max_pressure = 200000 Pa exceeds the hardware limit"),
    ({"gripper": float("nan")}, "gripper: max_pressure = nan Pa: must be a finite value > 0"),
])
def test_bad_end_effector_limits_are_refused(limits, match):
    with pytest.raises(BhaError, match=match):
        GatewayConfig(channel_names=CHANNEL_NAMES, channel_max_pressure_pa=limits)


def test_an_unwired_channel_is_refused_above_zero_and_changes_nothing():
    gw = make8(unwired=("gripper",))
    gw.on_setpoint(list(BELLOWS_NAMES), full(10_000), 0.0, T0)
    refused = gw.on_setpoint(["gripper"], [1_000.0], 0.0, T0 + 0.01)
    assert isinstance(refused, Rejection) and refused.reason is RejectReason.UNWIRED
    np.testing.assert_array_equal(gw.tick(T0 + 0.02), full(10_000) + [0.0, 0.0])
    assert gw.counters(T0)["rejected_unwired"] == 1
