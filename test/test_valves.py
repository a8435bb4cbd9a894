"""Valve model: exact first-order response, rate limit, pass-through."""
import numpy as np
import pytest

from bha_ros.model.valves import ValveModel


def test_first_order_step_matches_exponential():
    tau, dt = 0.05, 0.001
    valve = ValveModel(2, tau, 0.0)
    cmd = np.array([1e5, 5e4])
    for _ in range(100):  # 0.1 s = 2 tau
        p = valve.step(cmd, dt)
    np.testing.assert_allclose(p, cmd * (1 - np.exp(-0.1 / tau)), rtol=1e-9)


def test_rate_limit_caps_slope():
    valve = ValveModel(1, 0.0, 1e6)  # 1 bar per 0.1 s
    p = [valve.step([1.5e5], 0.01)[0] for _ in range(20)]
    assert p[0] == pytest.approx(1e4)
    assert p[9] == pytest.approx(1e5)
    assert p[-1] == pytest.approx(1.5e5)


def test_zero_lag_follows_command():
    valve = ValveModel(3, 0.0, 0.0)
    np.testing.assert_array_equal(valve.step([1.0, 2.0, 3.0], 0.001), [1.0, 2.0, 3.0])


def test_rejects_negative_time_constant():
    with pytest.raises(ValueError, match="time_constant_s"):
        ValveModel(1, -1.0, 0.0)
