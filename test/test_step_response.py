"""Step-target and load-step figures on synthetic tip signals with known answers."""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from bha_ros.analysis.step_response import disturbance_metrics, step_metrics
from bha_ros.errors import BhaError

DT = 1e-3  # 1 kHz samples: discretisation errors below a millisecond
TARGET = np.array([0.10, 0.02, 0.30])


def along_x(t, x_offset_m):
    """Tip at TARGET except x = TARGET x + offset(t)."""
    tip = np.tile(TARGET, (len(t), 1))
    tip[:, 0] += x_offset_m
    return tip


def test_first_order_approach_settles_at_tau_ln_a_over_tolerance():
    t = np.arange(0.0, 3.0, DT)
    a, tau = 0.05, 0.3  # starts 50 mm short of the target, time constant 0.3 s
    m = step_metrics(t + 2.0, along_x(t, -a * np.exp(-t / tau)), TARGET, 2.0, 5.0)
    assert m.step_m == pytest.approx(a)
    assert m.time_to_tolerance_s == pytest.approx(tau * math.log(a / 2e-3), abs=DT)
    assert m.settled_error_m == pytest.approx(a * math.exp(-(3.0 - DT) / tau), rel=1e-9)
    assert m.overshoot_m == 0.0
    assert m.path_deviation_m == pytest.approx(0.0, abs=1e-12)  # straight along x


def test_underdamped_step_overshoot_is_the_second_order_formula():
    t = np.arange(0.0, 3.0, DT)
    a, zeta, fn = 0.04, 0.2, 3.0
    wn, wd = 2 * math.pi * fn, 2 * math.pi * fn * math.sqrt(1 - zeta**2)
    x = -a * np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t))
    m = step_metrics(t, along_x(t, x), TARGET, 0.0, 3.0)
    assert m.overshoot_m == pytest.approx(a * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), rel=1e-3)
    # Settled: the last time |x| > 2 mm is before the envelope a e^(-zeta wn t) falls below 2 mm.
    envelope_s = math.log(a / 2e-3) / (zeta * wn) + math.log(1 / math.sqrt(1 - zeta**2)) / (zeta * wn)
    assert 0 < m.time_to_tolerance_s <= envelope_s + DT
    late = np.abs(x[t >= m.time_to_tolerance_s])
    assert late.max() <= 2e-3 and np.abs(x[t < m.time_to_tolerance_s][-1]) > 2e-3


def test_a_sideways_move_that_dips_is_its_dip_off_the_line():
    """From 100 mm to the left of TARGET to TARGET, dipping by d sin(pi x) in z on the way
    (x the fraction of the way done, on a minimum-jerk profile): the deviation is d."""
    t = np.arange(0.0, 2.0, DT)
    s = np.clip(t / 1.5, 0.0, 1.0)
    x = s**3 * (10 - 15 * s + 6 * s**2)
    tip = np.tile(TARGET, (len(t), 1))
    tip[:, 0] += -0.1 * (1 - x)
    dip = 0.007
    tip[:, 2] -= dip * np.sin(np.pi * x)
    m = step_metrics(t, tip, TARGET, 0.0, 2.0)
    assert m.path_deviation_m == pytest.approx(dip, rel=1e-4)
    assert m.overshoot_m == 0.0


def test_a_tip_that_stays_3_mm_off_never_settles():
    t = np.arange(0.0, 1.0, 0.01)
    tip = along_x(t, np.where(t < 0.1, -0.02, 0.003))
    m = step_metrics(t, tip, TARGET, 0.0, 1.0)
    assert m.settled_error_m == pytest.approx(0.003)
    assert m.time_to_tolerance_s is None
    assert m.overshoot_m == pytest.approx(0.003)  # 3 mm past the target along the travel


def test_only_samples_inside_the_window_count():
    t = np.arange(0.0, 2.0, 0.01)
    tip = along_x(t, np.where(t < 1.0, 0.0, 0.05))  # the next step begins at 1 s
    m = step_metrics(t, tip, TARGET, 0.0, 1.0)
    assert m.settled_error_m == 0.0 and m.time_to_tolerance_s == 0.0 and m.step_m == 0.0


def test_push_peak_and_recovery_of_a_known_pulse():
    t = np.arange(0.0, 3.0, DT)
    peak, tau = 0.008, 0.25  # deviation P (t/tau) e^(1 - t/tau): peak P at t = tau
    deviation = peak * (t / tau) * np.exp(1 - t / tau)
    tip = np.tile(TARGET, (len(t), 1))
    tip[:, 1] += deviation
    m = disturbance_metrics(t + 10.0, tip, TARGET, 10.0, 13.0)
    assert m.peak_deviation_m == pytest.approx(peak, rel=1e-5)
    recovery = brentq(lambda s: peak * (s / tau) * math.exp(1 - s / tau) - 2e-3, tau, 3.0)
    assert m.recovery_time_s == pytest.approx(recovery, abs=DT)
    assert m.final_deviation_m == pytest.approx(deviation[-1])


def test_a_push_that_is_not_recovered():
    t = np.arange(0.0, 1.0, 0.01)
    tip = along_x(t, 0.01 * (1 - np.exp(-t / 0.1)))  # pushed 10 mm away and left there
    m = disturbance_metrics(t, tip, TARGET, 0.0, 1.0)
    assert m.recovery_time_s is None and m.peak_deviation_m == pytest.approx(0.01, rel=1e-3)


@pytest.mark.parametrize("args,match", [
    ((np.arange(5.0), np.zeros((5, 3)), TARGET, 1.0, 1.0), "must end after it starts"),
    ((np.arange(5.0), np.zeros((5, 3)), TARGET, 10.0, 20.0), "fewer than 2 tip samples"),
    ((np.arange(5.0), np.zeros((5, 2)), TARGET, 0.0, 5.0), r"tip positions \(n, 3\)"),
])
def test_bad_windows_are_clear_errors(args, match):
    with pytest.raises(BhaError, match=match):
        step_metrics(*args)
