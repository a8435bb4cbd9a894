"""One owner of the arm at a time, without DDS: who owns it, take-over, lapse after the
watchdog time, release on disable/deactivate, and the thinned verdict stream."""
import numpy as np
import pytest

from bha_ros.command.gateway import Gateway, GatewayConfig, NoticeLevel
from bha_ros.command.ownership import ANONYMOUS, Ownership, YieldToOwner, source_name
from bha_ros.command.validate import Rejection, RejectReason
from bha_ros.command.verdicts import SenderWatch, Verdict, VerdictThrottle
from bha_ros.errors import BhaError
from bha_ros.names import BELLOWS_NAMES

T0 = 1000.0


def gateway(timeout_s=1.0):
    return Gateway(GatewayConfig(channel_names=BELLOWS_NAMES, slew_rate_pa_per_s=1e9,
                                 watchdog_timeout_s=timeout_s), T0)


def full(value):
    return [float(value)] * len(BELLOWS_NAMES)


def send(gw, source, value, now, take_over=False):
    return gw.on_setpoint([], full(value), 0.0, now, source=source, take_over=take_over)


def test_empty_source_is_anonymous():
    assert source_name("") == source_name("  ") == ANONYMOUS
    assert source_name(" bha_send ") == "bha_send"


def test_first_source_owns_the_arm_others_are_refused_and_the_command_is_the_owners():
    gw = gateway()
    assert not isinstance(send(gw, "controller", 10_000, T0), Rejection)
    refused = send(gw, "bha_send", 50_000, T0 + 0.01)
    assert isinstance(refused, Rejection) and refused.reason is RejectReason.NOT_OWNER
    assert "owned by controller" in refused.message and "take_over" in refused.message
    assert gw.owner == "controller"
    np.testing.assert_array_equal(gw.tick(T0 + 0.02), full(10_000))
    counters = gw.counters(T0 + 0.02)
    assert counters["accepted"] == 1 and counters["rejected_not_owner"] == 1
    assert counters["owner"] == "controller"


def test_take_over_preempts_the_owner_never_interleaved():
    gw = gateway()
    send(gw, "controller", 10_000, T0)
    assert not isinstance(send(gw, "bha_send", 50_000, T0 + 0.01, take_over=True), Rejection)
    notices = gw.take_notices()
    assert any(n.level is NoticeLevel.WARNING and "bha_send took the arm over from controller" in n.text
               for n in notices)
    # The controller keeps publishing at 50 Hz: every one of its set-points is refused and the
    # command stays the manual one.
    for k in range(1, 20):
        refused = send(gw, "controller", 10_000, T0 + 0.01 + 0.02 * k)
        assert isinstance(refused, Rejection) and refused.reason is RejectReason.NOT_OWNER
        assert not isinstance(send(gw, "bha_send", 50_000, T0 + 0.02 + 0.02 * k), Rejection)
        np.testing.assert_array_equal(gw.tick(T0 + 0.025 + 0.02 * k) if k == 1 else gw.command_pa, full(50_000))


def test_owner_lapses_after_the_watchdog_time_then_first_come():
    gw = gateway(timeout_s=0.5)
    send(gw, "bha_send", 50_000, T0)
    assert isinstance(send(gw, "controller", 10_000, T0 + 0.49), Rejection)
    gw.tick(T0 + 0.5)  # silent for the watchdog time: vented and free
    assert gw.owner is None
    assert any("silent for 0.5 s" in n.text for n in gw.take_notices())
    assert not isinstance(send(gw, "controller", 10_000, T0 + 0.6), Rejection)
    assert gw.owner == "controller"


def test_lapse_follows_a_run_time_watchdog_change():
    gw = gateway(timeout_s=1.0)
    gw.set_watchdog_timeout(0.2)
    send(gw, "a", 1.0, T0)
    assert not isinstance(send(gw, "b", 1.0, T0 + 0.25), Rejection)


def test_a_refused_setpoint_does_not_take_or_keep_the_arm():
    gw = gateway()
    bad = gw.on_setpoint([], full(-1.0), 0.0, T0, source="bha_send", take_over=True)
    assert isinstance(bad, Rejection) and bad.reason is RejectReason.NEGATIVE
    assert gw.owner is None
    send(gw, "controller", 1.0, T0)
    gw.on_setpoint([], full(-1.0), 0.0, T0 + 0.1, source="bha_send", take_over=True)
    assert gw.owner == "controller"


@pytest.mark.parametrize("stop", ["disable", "deactivate"])
def test_disable_and_deactivate_free_the_arm(stop):
    gw = gateway()
    send(gw, "bha_send", 1.0, T0)
    if stop == "disable":
        gw.enable(False)
        gw.enable(True)
    else:
        gw.deactivate(T0 + 0.1)
        gw.activate(T0 + 0.1)
    assert gw.owner is None
    assert not isinstance(send(gw, "controller", 1.0, T0 + 0.2), Rejection)


def test_ownership_lapse_must_be_positive():
    with pytest.raises(BhaError, match="must be > 0"):
        Ownership(0.0)


def verdict(source="c", stamp=0, accepted=True, reason="", owner="c"):
    return Verdict(source, stamp, accepted, reason, "", owner)


def test_verdicts_thinned_for_a_50_hz_source():
    throttle = VerdictThrottle(period_s=0.25)
    published = []
    for k in range(50):  # 1 s at 50 Hz, all accepted
        now = T0 + 0.02 * k
        published += throttle.add(verdict(stamp=k), now)
        published += throttle.due(now + 0.001)
    assert 3 <= len(published) <= 5  # the first, then one per 0.25 s


def test_a_changed_verdict_goes_out_at_once_after_the_pending_one():
    throttle = VerdictThrottle(period_s=0.25)
    assert throttle.add(verdict(stamp=100), T0) == [verdict(stamp=100)]
    assert throttle.add(verdict(stamp=102), T0 + 0.02) == []  # pending
    refused = verdict(stamp=104, accepted=False, reason="not_owner", owner="m")
    assert throttle.add(refused, T0 + 0.04) == [verdict(stamp=102), refused]
    assert throttle.due(T0 + 1.0) == []


def test_every_setpoint_has_its_verdict_in_the_first_status_at_or_after_its_stamp():
    # The guarantee `bha send` relies on, over a random mix of verdicts and sources.
    rng = np.random.default_rng(1)
    throttle = VerdictThrottle(period_s=0.25)
    truth, published = [], []
    for k in range(400):
        now = T0 + 0.01 * k
        source = "ab"[int(rng.integers(2))]
        accepted = bool(rng.random() < 0.8)
        v = verdict(source=source, stamp=k, accepted=accepted, reason="" if accepted else "stale")
        truth.append(v)
        published += throttle.add(v, now)
        published += throttle.due(now + 0.005)
    published += throttle.due(T0 + 100.0)
    for v in truth:
        first = next(p for p in published if p.source == v.source and p.stamp_ns >= v.stamp_ns)
        assert first.kind == v.kind, v


def test_a_late_lone_setpoint_gets_its_verdict_from_due():
    throttle = VerdictThrottle(period_s=0.25)
    throttle.add(verdict(stamp=100), T0)
    assert throttle.add(verdict(stamp=110), T0 + 0.1) == []
    assert throttle.due(T0 + 0.2) == []
    assert throttle.due(T0 + 0.26) == [verdict(stamp=110)]


def test_controller_pauses_on_preemption_and_resumes_only_when_enabled_with_take_over():
    y = YieldToOwner()
    assert y.on_status("controller", 1.0, True, "", "controller") is None and y.paused_by is None
    assert y.on_status("bha_send", 1.1, True, "", "bha_send") is None  # another source's verdict
    line = y.on_status("controller", 1.2, False, "not_owner", "bha_send")
    assert line is not None and "bha_send took the arm over" in line and y.paused_by == "bha_send"
    assert y.on_status("controller", 1.3, False, "not_owner", "bha_send") is None  # said once
    y.enable(2.0)
    assert y.paused_by is None and y.take_over
    # A refusal still in flight from before the enable does not pause it again.
    assert y.on_status("controller", 1.9, False, "not_owner", "bha_send") is None and y.paused_by is None
    y.on_status("controller", 2.1, True, "", "controller")
    assert not y.take_over


def test_controller_is_not_paused_by_other_refusals():
    y = YieldToOwner()
    for reason in ("disabled", "inactive", "stale"):
        assert y.on_status("controller", 1.0, False, reason, "") is None
    assert y.paused_by is None


def test_sender_watch_sees_its_refusal_and_the_verdict_on_its_last_setpoint():
    watch = SenderWatch("bha_send")
    watch.heard(verdict(source="bha_send", stamp=5, accepted=False, reason="stale"))  # before it started
    watch.sent(10)
    watch.sent(20)
    watch.heard(verdict(source="controller", stamp=30, accepted=False, reason="not_owner"))
    watch.heard(verdict(source="bha_send", stamp=10))
    assert watch.refusal is None and not watch.confirmed
    watch.heard(verdict(source="bha_send", stamp=20, accepted=False, reason="not_owner", owner="controller"))
    assert watch.confirmed and watch.refusal is not None and watch.refusal.owner == "controller"
