"""MoveTip goals (pure): checks, phases, settling, timeout, cancel, preemption; the law's hold
and per-move duration on the toy linear arm."""
import math

import numpy as np
import pytest
from test_control_tip import TOY_GAINS, LaggedPlant, LinearArm

from bha_ros.command.slew import DEFAULT_SLEW_RATE_PA_PER_S
from bha_ros.control.move_tip import (
    ABORTED,
    CANCELED,
    MIN_DURATION_S,
    PHASE_MOVING,
    PHASE_SETTLING,
    SUCCEEDED,
    GoalAdmission,
    MoveTipProgress,
    MoveTipSlot,
    check_goal,
)
from bha_ros.control.tip_controller import ControllerGains, TipController, _min_jerk
from bha_ros.errors import BhaError

DT = 0.02


def _goal(duration=1.0, tolerance=1e-3):
    return check_goal(np.array([0.0, 0.0, 0.4]), tolerance, duration, default_duration_s=2.0)


@pytest.mark.parametrize("field,args", [
    ("target", ([0.0, math.nan, 0.4], 1e-3, 0.0)), ("target", ([0.0, 0.4], 1e-3, 0.0)),
    ("tolerance", ([0, 0, 0.4], 0.0, 0.0)), ("tolerance", ([0, 0, 0.4], math.inf, 0.0)),
    ("duration", ([0, 0, 0.4], 1e-3, -1.0)), ("duration", ([0, 0, 0.4], 1e-3, 1e6)),
    ("duration", ([0, 0, 0.4], 1e-3, 1e-9)), ("duration", ([0, 0, 0.4], 1e-3, 0.29))])
def test_bad_goal_fields_are_named(field, args):
    with pytest.raises(BhaError, match=f"^{field}: "):
        check_goal(np.array(args[0]), args[1], args[2], default_duration_s=1.5)


def test_zero_duration_takes_the_controllers_transition():
    assert check_goal(np.zeros(3), 1e-3, 0.0, default_duration_s=1.5).duration_s == 1.5
    assert check_goal(np.zeros(3), 1e-3, 4.0, default_duration_s=1.5).duration_s == 4.0


def test_too_short_a_move_is_refused_in_one_line_with_the_limit():
    with pytest.raises(BhaError, match=r"^duration: 1e-09 not allowed: .* within 0\.3\.\.600 s") as err:
        check_goal(np.zeros(3), 1e-3, 1e-9, default_duration_s=1.5)
    assert "\n" not in str(err.value)
    assert check_goal(np.zeros(3), 1e-3, MIN_DURATION_S, default_duration_s=1.5).duration_s == MIN_DURATION_S
    # duration 0 with the controller's transition set below the limit: the reason names it.
    with pytest.raises(BhaError, match=r"^duration: 0 takes the controller's transition time, 0\.1 s"):
        check_goal(np.zeros(3), 1e-3, 0.0, default_duration_s=0.1)


def _steepest_blend_pa_per_s(change_pa: float, duration_s: float) -> float:
    """Largest slope of the controller's minimum-jerk blend of `change_pa` over `duration_s`, sampled finely."""
    t = np.linspace(0.0, duration_s, 3001)
    p = np.array([_min_jerk(s) for s in t / duration_s]) * change_pa
    return float(np.max(np.diff(p) / np.diff(t)))


def test_shortest_move_keeps_the_largest_change_within_the_gateways_slew_limit():
    # A full-range change (1.5 bar) over the shortest move passes the gateway unaltered; the
    # limit is not loose: 10 % shorter would be cut.
    assert _steepest_blend_pa_per_s(1.5e5, MIN_DURATION_S) <= DEFAULT_SLEW_RATE_PA_PER_S
    assert _steepest_blend_pa_per_s(1.5e5, 0.9 * MIN_DURATION_S) > DEFAULT_SLEW_RATE_PA_PER_S


def test_admission_takes_one_pending_goal_and_rejects_the_rest_until_it_runs():
    admission = GoalAdmission(max_pending=1)
    assert admission.admit()
    assert not admission.admit() and not admission.admit()
    admission.release()                      # the pending goal started (or ended)
    assert admission.admit()
    assert (admission.accepted, admission.rejected, admission.pending) == (2, 2, 1)
    admission.release()
    with pytest.raises(RuntimeError):
        admission.release()
    with pytest.raises(BhaError, match="^max_pending: 0 not allowed"):
        GoalAdmission(max_pending=0)


def test_phases_and_settling_need_an_unbroken_stay_within_tolerance():
    p = MoveTipProgress(_goal(duration=1.0), settle_time_s=0.2, settle_timeout_s=5.0)
    steps = 0
    while p.elapsed_s < 1.0 - 1e-9:
        assert p.phase == PHASE_MOVING
        assert p.step(DT, 0.0) is None      # within tolerance while moving does not count
        steps += 1
    assert steps == 50 and p.phase == PHASE_SETTLING
    for _ in range(5):
        assert p.step(DT, 0.5e-3) is None
    assert p.step(DT, 2e-3) is None          # one period outside restarts the count
    outcome = None
    n = 0
    while outcome is None:
        outcome = p.step(DT, 0.5e-3)
        n += 1
    assert n == 10 and outcome.status == SUCCEEDED and outcome.message == "settled"
    assert outcome.error_m == 0.5e-3 and outcome.elapsed_s == pytest.approx(1.0 + 16 * DT)


def test_goal_that_never_settles_is_aborted_after_the_timeout():
    p = MoveTipProgress(_goal(duration=0.5), settle_time_s=0.2, settle_timeout_s=1.0)
    outcome = None
    while outcome is None:
        outcome = p.step(DT, 3e-3)
    assert outcome.status == ABORTED and "not settled within 1 s" in outcome.message
    assert outcome.elapsed_s == pytest.approx(1.5)


def test_new_goal_preempts_and_cancel_ends_the_current():
    slot = MoveTipSlot()
    first = MoveTipProgress(_goal(), 0.2, 5.0)
    assert slot.start(first) is None
    slot.step(DT, 4e-3)
    preempted = slot.start(MoveTipProgress(_goal(), 0.2, 5.0))
    assert preempted.status == ABORTED and preempted.message == "preempted by a newer goal"
    assert preempted.error_m == 4e-3
    cancelled = slot.cancel()
    assert cancelled.status == CANCELED and slot.current is None and slot.cancel() is None


def test_per_move_duration_stretches_the_blend():
    arm = LinearArm()
    target = arm.static_tip(np.full(6, 0.6e5))
    for duration in (0.5, 2.0):
        ctl = TipController(arm, 6, ControllerGains(**TOY_GAINS))
        ctl.set_target(target, transition_s=duration)
        u = [ctl.update(arm.static_tip(np.zeros(6)), DT) for _ in range(int(round(0.5 / DT)))]
        # Half a second in, the short move has all its pressure, the long one a small part.
        share = np.linalg.norm(u[-1]) / np.linalg.norm(ctl.ff.pressures_pa)
        assert (share > 0.95) if duration == 0.5 else (share < 0.2), (duration, share)


def test_hold_keeps_the_shape_where_the_move_was_stopped():
    arm = LinearArm()
    ctl = TipController(arm, 6, ControllerGains(**dict(TOY_GAINS, transition_s=2.0)))
    plant = LaggedPlant(arm)
    ctl.set_target(arm.static_tip(np.full(6, 0.8e5)))
    tip = plant.tip
    for _ in range(int(round(0.8 / DT))):       # 40 % of the move
        tip = plant.step(ctl.update(tip, DT), DT)
    ctl.hold()
    held = ctl.ff.pressures_pa.copy()
    assert 0.1 * 0.8e5 < held.mean() < 0.9 * 0.8e5    # stopped part-way, not at either end
    for _ in range(int(round(3.0 / DT))):
        u = ctl.update(tip, DT)
        tip = plant.step(u, DT)
    np.testing.assert_allclose(u, held, rtol=1e-3)    # exact model: only the lag is corrected
    assert np.linalg.norm(tip - arm.static_tip(held)) < 1e-4
