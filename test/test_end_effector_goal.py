"""End-effector goals (pure): range checks against the model's laws, reached, stalled on an
object, timed out, on the first-order lag of bha_ros.model.end_effector."""
from __future__ import annotations

import math

import pytest

from bha_ros.control.end_effector_goal import (
    ABORTED,
    GRIPPER,
    ROTATION,
    SUCCEEDED,
    JointProgress,
    Settling,
    gripper_goal,
    refused_channel,
    rotation_goal,
)
from bha_ros.errors import BhaError
from bha_ros.model.end_effector import at_rest, load_end_effector, step
from bha_ros.share import model_config_path

PARAMS = load_end_effector(model_config_path("full", ""))
DT = 0.02


def test_a_gripper_goal_holds_the_pressure_of_its_opening():
    closed, opened = PARAMS.gripper_limits_m
    goal = gripper_goal(PARAMS, (closed + opened) / 2, 0.0)
    assert goal.channel == GRIPPER
    assert PARAMS.gripper_position_m(goal.pressure_pa) == pytest.approx((closed + opened) / 2)


@pytest.mark.parametrize("position, effort, message", [
    (1.0, 0.0, r"command.position: gripper opening 1 m not allowed: must be 0 to 0.08 m"),
    (-0.01, 0.0, r"command.position: gripper opening -0.01 m not allowed"),
    (math.nan, 0.0, r"command.position: gripper opening nan m not allowed"),
    (0.04, -1.0, r"command.max_effort: -1.0 N not allowed: must be a finite force >= 0 N"),
    (0.04, math.inf, r"command.max_effort: inf N not allowed"),
])
def test_a_gripper_goal_outside_its_range_is_refused_in_one_line(position, effort, message):
    with pytest.raises(BhaError, match=message) as err:
        gripper_goal(PARAMS, position, effort)
    assert "\n" not in str(err.value)


def test_a_rotation_goal_outside_the_joint_range_is_refused():
    lo, hi = PARAMS.rotation_limits_rad
    assert rotation_goal(PARAMS, hi / 2).channel == ROTATION
    with pytest.raises(BhaError, match=r"angle: rotation angle 3 rad not allowed"):
        rotation_goal(PARAMS, 3.0)
    with pytest.raises(BhaError, match=r"tolerance: 0 not allowed"):
        rotation_goal(PARAMS, hi / 2, 0)


def _run(goal, settling: Settling, stall_width_m: float | None = None, start_pa: float = 0.0):
    """The goal against the model's lag with the held pressure applied at once (no slew)."""
    state = at_rest(PARAMS, rotation_pa=start_pa if goal.channel == ROTATION else 0.0,
                    gripper_pa=start_pa if goal.channel == GRIPPER else 0.0)
    progress = JointProgress(goal, settling)
    for reading in range(int(60 / DT)):
        rot = goal.pressure_pa if goal.channel == ROTATION else 0.0
        grip = goal.pressure_pa if goal.channel == GRIPPER else 0.0
        state = step(PARAMS, state, rot, grip, DT, stall_width_m)
        position = state.gripper_position_m if goal.channel == GRIPPER else state.angle_rad
        outcome = progress.step(DT, position, goal.pressure_pa, reading)
        if outcome is not None:
            return outcome
    raise AssertionError("the goal never ended")


def test_the_gripper_reaches_an_opening_with_nothing_between_the_fingers():
    outcome = _run(gripper_goal(PARAMS, 0.02, 0.0), Settling(timeout_s=30.0))
    assert (outcome.status, outcome.reached_goal, outcome.stalled) == (SUCCEEDED, True, False)
    assert outcome.position == pytest.approx(0.02, abs=1e-3)


def test_the_gripper_closing_on_an_object_stalls_at_its_width():
    outcome = _run(gripper_goal(PARAMS, 0.0, 0.0), Settling(timeout_s=30.0), stall_width_m=0.04)
    assert (outcome.status, outcome.reached_goal, outcome.stalled) == (SUCCEEDED, False, True)
    assert outcome.position == pytest.approx(0.04)
    assert "stalled at 40.0 mm" in outcome.message


def test_a_gripper_still_moving_towards_its_pressure_is_not_stalled():
    # The pressure has not reached its command (slewing): a slow opening is not an object.
    goal = gripper_goal(PARAMS, 0.0, 0.0)
    progress = JointProgress(goal, Settling(timeout_s=2.0))
    outcomes = [progress.step(DT, 0.05, goal.pressure_pa / 2, i) for i in range(int(1.9 / DT))]
    assert not any(outcomes)
    final = progress.step(0.2, 0.05, goal.pressure_pa / 2, 1000)
    assert final.status == ABORTED and "not reached within 2 s" in final.message and not final.stalled


def test_a_slow_approach_is_not_a_stall_however_often_the_controller_looks():
    # A slowed simulation: the controller steps 10 times per new reading of the opening; the
    # free gripper's lag still closes by more than the band between 6 readings, so no stall.
    goal = gripper_goal(PARAMS, 0.03, 0.0)
    progress = JointProgress(goal, Settling(timeout_s=600.0))
    state = at_rest(PARAMS)
    outcome = None
    for reading in range(2000):
        state = step(PARAMS, state, 0.0, goal.pressure_pa, 0.05)  # a reading every 50 ms of the arm
        for _ in range(10):
            outcome = outcome or progress.step(DT, state.gripper_position_m, goal.pressure_pa, reading)
        if outcome:
            break
    assert outcome is not None and (outcome.reached_goal, outcome.stalled) == (True, False), outcome


def test_the_rotation_reaches_its_angle_and_reports_how_long_it_took():
    goal = rotation_goal(PARAMS, 1.0)
    outcome = _run(goal, Settling(timeout_s=30.0))
    assert (outcome.status, outcome.reached_goal) == (SUCCEEDED, True)
    assert abs(outcome.position - 1.0) <= goal.tolerance
    # First-order lag from 0 to within 1 deg of 1 rad, then the settle time.
    tau = PARAMS.rotation_time_constant_s
    assert outcome.elapsed_s == pytest.approx(tau * math.log(1.0 / goal.tolerance) + 0.2, abs=3 * DT)


def test_a_goal_without_measurements_is_aborted_at_its_timeout():
    progress = JointProgress(rotation_goal(PARAMS, 0.5), Settling(timeout_s=1.0))
    outcomes = [progress.step(DT, math.nan, math.nan, 0) for _ in range(60)]
    ended = [o for o in outcomes if o is not None]
    assert ended[0].status == ABORTED and ended[0].message == "no rotation measurement within 1 s"
    assert math.isnan(ended[0].position)


def test_a_gateway_refusal_names_the_channel_whose_value_it_refuses():
    assert refused_channel("above_max", "gripper = 150000 Pa: above max_pressure 100000 Pa") == GRIPPER
    assert refused_channel("unwired", "rotation = 5000 Pa: channel 'rotation' is not wired") == ROTATION
    # Not a value of an end-effector channel: the bellows', or not about a value at all.
    assert refused_channel("above_max", "s1_b1 = 160000 Pa: above max_pressure 150000 Pa") is None
    assert refused_channel("not_owner", "gripper = ...") is None
