"""LogThrottle: the first warning of each reason at once, then counted summaries."""
import pytest

from bha_ros.log_throttle import LogThrottle


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def log():
    lines: list[str] = []
    clock = FakeClock()
    return LogThrottle(lines.append, period_s=5.0, clock=clock), lines, clock


def test_100_hz_of_one_bad_input_writes_the_first_then_one_summary_per_period(log):
    throttle, lines, clock = log
    for i in range(1000):  # 10 s at 100 Hz
        clock.now = i * 0.01
        throttle.warn("not_finite", f"bad #{i}")
    assert lines == ["bad #0", "500 more in the last 5.0 s, latest: bad #500"]
    clock.now = 10.0
    throttle.flush()
    assert lines[-1] == "499 more in the last 5.0 s, latest: bad #999"
    assert len(lines) == 3


def test_each_reason_is_written_the_first_time(log):
    throttle, lines, clock = log
    throttle.warn("count", "wrong count")
    throttle.warn("range", "out of range")
    throttle.warn("count", "wrong count again")
    assert lines == ["wrong count", "out of range"]


def test_flush_writes_nothing_before_the_period_or_without_repeats(log):
    throttle, lines, clock = log
    throttle.warn("a", "first")
    clock.now = 100.0
    throttle.flush()  # no repeats: nothing to summarise
    assert lines == ["first"]
    throttle.warn("a", "second")  # a repeat after a long quiet: written at once, as a summary
    assert lines == ["first", "1 more in the last 100.0 s, latest: second"]
    clock.now = 101.0
    throttle.warn("a", "third")
    throttle.flush()
    assert len(lines) == 2  # counted, due at 105 s
    clock.now = 105.0
    throttle.flush()
    assert lines[-1] == "1 more in the last 5.0 s, latest: third"


def test_period_must_be_positive():
    with pytest.raises(ValueError, match="period_s must be > 0"):
        LogThrottle(print, period_s=0.0)
