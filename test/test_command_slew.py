"""Slew limiter: at most rate * dt per channel per update, exact arrival, explicit time."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bha_ros.command.slew import DEFAULT_SLEW_RATE_PA_PER_S, SlewLimiter
from bha_ros.errors import BhaError

# Same examples on every run (no flaky draws), no per-example deadline on a loaded machine.
PROPERTY = settings(derandomize=True, database=None, deadline=None)


def test_default_is_half_a_bar_per_50_ms():
    assert DEFAULT_SLEW_RATE_PA_PER_S == pytest.approx(0.5e5 / 0.05, rel=1e-12)
    assert SlewLimiter().rate_pa_per_s == pytest.approx(1e6, rel=1e-12)


def test_step_is_spread_over_the_allowed_time():
    limiter = SlewLimiter()  # 1e6 Pa/s: 50 000 Pa per 50 ms
    target = [150_000.0, 0, 0, 0, 0, 20_000.0]
    np.testing.assert_array_equal(limiter.update(target, 0.0), np.zeros(6))  # anchors time
    out = limiter.update(target, 0.05)
    np.testing.assert_allclose(out, [50_000.0, 0, 0, 0, 0, 20_000.0], rtol=0, atol=1e-6)
    out = limiter.update(target, 0.10)
    np.testing.assert_allclose(out[0], 100_000.0, rtol=0, atol=1e-6)
    out = limiter.update(target, 0.15)
    assert out[0] == 150_000.0 and limiter.settled(target)  # lands exactly
    np.testing.assert_array_equal(limiter.update(target, 1.0), target)


def test_downward_steps_are_limited_too():
    limiter = SlewLimiter(2e5, initial_pa=[100_000.0, 0.0])
    limiter.update([0.0, 0.0], 10.0)
    np.testing.assert_allclose(limiter.update([0.0, 0.0], 10.1), [80_000.0, 0.0], rtol=0, atol=1e-6)


def test_clock_going_backwards_reanchors_without_moving():
    limiter = SlewLimiter(1e6)
    limiter.update([1e5] * 6, 5.0)
    np.testing.assert_array_equal(limiter.update([1e5] * 6, 1.0), np.zeros(6))
    np.testing.assert_allclose(limiter.update([1e5] * 6, 1.01), [1e4] * 6, rtol=0, atol=1e-6)


def test_reset_jumps_without_limit():
    limiter = SlewLimiter(1e6, initial_pa=[1e5] * 6)
    limiter.reset(np.zeros(6), 3.0)
    np.testing.assert_array_equal(limiter.output, np.zeros(6))


@pytest.mark.parametrize("rate", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_rate_is_refused(rate):
    with pytest.raises(BhaError, match="slew rate"):
        SlewLimiter(rate)


def test_wrong_channel_count_is_refused():
    with pytest.raises(BhaError, match="5 values given, it limits 6"):
        SlewLimiter().update([0.0] * 5, 0.0)


@PROPERTY
@given(st.floats(1e3, 1e7),
       st.lists(st.tuples(st.floats(0.0, 0.2), st.lists(st.floats(0, 1.5e5), min_size=3,
                                                        max_size=3)), min_size=1, max_size=30))
def test_never_faster_than_the_rate_and_never_past_the_target(rate, steps):
    # Invariants: |change| <= rate * dt on every channel; the output stays between its
    # previous value and the target (no overshoot).
    limiter = SlewLimiter(rate, channels=3)
    now = 0.0
    previous = limiter.update([0.0] * 3, now)
    for dt, target in steps:
        now += dt
        out = limiter.update(target, now)
        assert np.all(np.abs(out - previous) <= rate * dt * (1 + 1e-12) + 1e-9)
        low = np.minimum(previous, target)
        high = np.maximum(previous, target)
        assert np.all(out >= low - 1e-9) and np.all(out <= high + 1e-9)
        previous = out
