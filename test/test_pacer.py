"""Real-time pacing with a fake clock: steps due per call, at most one publish period, no steps
while ahead, re-anchoring after a stall, as fast as possible with factor 0."""
import pytest

from bha_ros.errors import BhaError
from bha_ros.pacer import RealTimePacer

DT = 0.001
PER_PUBLISH = 10  # 10 ms publish period


def paced(rtf=1.0, wall0=50.0, sim0=0.0):
    pacer = RealTimePacer(DT, PER_PUBLISH, rtf)
    pacer.anchor(wall0, sim0)
    return pacer


def run(pacer, wall_s, sim_s):
    """Take the due steps like the simulator does; return the new simulated time."""
    due = pacer.due(wall_s, sim_s)
    return sim_s + due.steps * DT, due


def test_steps_follow_the_wall_clock():
    pacer = paced()
    assert pacer.due(50.0, 0.0).steps == 0
    assert pacer.due(50.004, 0.0).steps == 4
    assert pacer.due(50.010, 0.0).steps == 10  # exactly ten steps: no rounding down to nine


def test_at_most_one_publish_period_per_call_then_catches_up():
    pacer = paced()
    sim = 0.0
    sim, due = run(pacer, 50.035, sim)  # 35 ms behind
    assert (due.steps, due.overrun) == (10, False)
    sim, due = run(pacer, 50.035, sim)
    assert due.steps == 10
    sim, due = run(pacer, 50.035, sim)
    assert due.steps == 10
    sim, due = run(pacer, 50.035, sim)
    assert due.steps == 5
    assert pacer.due(50.035, sim).steps == 0
    assert sim == pytest.approx(0.035)


def test_ahead_of_the_clock_no_steps():
    pacer = paced()
    assert pacer.due(50.001, 0.005).steps == 0
    assert pacer.lag_s(50.001, 0.005) == pytest.approx(-0.004)


def test_real_time_factor_scales_simulated_time():
    pacer = paced(rtf=0.5)
    assert pacer.due(50.010, 0.0).steps == 5
    fast = paced(rtf=2.0)
    assert fast.due(50.004, 0.0).steps == 8


def test_stall_re_anchors_instead_of_a_burst():
    pacer = paced()
    sim, due = run(pacer, 50.2, 0.0)  # 200 ms behind: more than 5 publish periods
    assert due.overrun and due.steps == PER_PUBLISH
    # Paced from the stall on: the lost 200 ms are not made up.
    assert pacer.due(50.2, sim).steps == 0
    assert pacer.due(50.215, sim).steps == 5


def test_lag_just_within_the_catch_up_limit_is_no_overrun():
    assert not paced().due(50.05, 0.0).overrun
    assert paced().due(50.0501, 0.0).overrun


def test_slow_factor_does_not_count_overruns_for_a_normal_tick():
    # At factor 0.1 a timer tick comes every 100 ms of wall time: 1 publish period behind.
    pacer = paced(rtf=0.1)
    due = pacer.due(50.1, 0.0)
    assert (due.steps, due.overrun) == (10, False)


def test_factor_zero_runs_a_full_period_every_call():
    pacer = paced(rtf=0.0)
    assert pacer.due(0.0, 1e6).steps == PER_PUBLISH
    assert not pacer.due(0.0, 1e6).overrun


def test_changing_the_factor_then_re_anchoring():
    pacer = paced()
    pacer.set_real_time_factor(4.0)
    pacer.anchor(60.0, 1.0)
    assert pacer.due(60.001, 1.0).steps == 4


@pytest.mark.parametrize("args", [(0.0, 10, 1.0), (DT, 0, 1.0), (DT, 10, -1.0), (DT, 10, float("nan"))])
def test_bad_arguments_refused(args):
    with pytest.raises(BhaError):
        RealTimePacer(*args)
