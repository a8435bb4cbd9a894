"""Watchdog: trips strictly after the time-out without a set-point, counts trips once,
recovers on the next set-point; time is passed in."""
import pytest

from bha_ros.command.watchdog import DEFAULT_WATCHDOG_TIMEOUT_S, Watchdog, WatchdogAction
from bha_ros.errors import BhaError


def test_defaults_are_one_second_and_vent():
    dog = Watchdog()
    assert dog.timeout_s == DEFAULT_WATCHDOG_TIMEOUT_S == 1.0
    assert dog.action is WatchdogAction.VENT


def test_trips_only_after_the_timeout():
    dog = Watchdog(1.0)
    dog.feed(10.0)
    assert not dog.check(10.5)
    assert not dog.check(11.0)  # exactly the time-out: not yet stale
    assert dog.check(11.001)
    assert dog.trip_count == 1 and dog.tripped_at_s == 11.001


def test_feeding_keeps_it_quiet():
    dog = Watchdog(0.5)
    for i in range(20):
        dog.feed(i * 0.4)
        assert not dog.check(i * 0.4 + 0.45)
    assert dog.trip_count == 0


def test_trip_is_counted_once_and_ends_on_feed():
    dog = Watchdog(1.0, WatchdogAction.HOLD)
    dog.feed(0.0)
    assert dog.check(2.0) and dog.check(3.0) and dog.check(4.0)
    assert dog.trip_count == 1
    assert dog.feed(4.5) is True  # this feed ended a trip
    assert not dog.tripped and not dog.check(5.0)
    assert dog.feed(5.2) is False
    assert dog.check(6.3) and dog.trip_count == 2


def test_not_armed_before_the_first_setpoint():
    dog = Watchdog(1.0)
    assert not dog.check(100.0)
    assert dog.age_s(100.0) is None
    dog.feed(100.0)
    assert dog.age_s(100.25) == 0.25


def test_counters():
    dog = Watchdog(1.0)
    dog.feed(0.0)
    dog.check(5.0)
    assert dog.counters() == {"watchdog_trips": 1, "watchdog_tripped": 1}


def test_action_parsing():
    assert WatchdogAction.parse("hold") is WatchdogAction.HOLD
    assert WatchdogAction.parse("vent") is WatchdogAction.VENT
    with pytest.raises(BhaError, match="watchdog_action = 'stop': allowed: hold, vent"):
        WatchdogAction.parse("stop")


@pytest.mark.parametrize("timeout", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_timeout_is_refused(timeout):
    with pytest.raises(BhaError, match="watchdog_timeout"):
        Watchdog(timeout)
