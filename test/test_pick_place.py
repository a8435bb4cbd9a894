"""The pick-and-place task (pure): its phases, where the object must lie, what is refused, and
the per-phase figures of the demo's summary."""
from __future__ import annotations

import numpy as np
import pytest

from bha_ros.analysis.pick_place import PhaseSpan, phase_figures, pick_place_figure
from bha_ros.control.model_adapter import ArmTipModel
from bha_ros.control.pick_place import plan_pick_place
from bha_ros.control.tip_controller import ControllerGains, TipController
from bha_ros.errors import BhaError
from bha_ros.model.build import build_model
from bha_ros.model.end_effector import load_end_effector

CONFIG = "config/arm.yaml"


@pytest.fixture(scope="module")
def arm():
    model = build_model(CONFIG)
    law = TipController(ArmTipModel(model), len(model.bellows_names), ControllerGains())
    pick = model.static(np.array([0.5, 0.3, 0.3, 0.5, 0.3, 0.3]) * 1e5).tip_position_m.copy()
    place = model.static(np.array([0.3, 0.3, 0.5, 0.3, 0.3, 0.5]) * 1e5).tip_position_m.copy()
    return model, law, load_end_effector(CONFIG), pick, place


def test_the_plan_picks_lifts_turns_and_places(arm):
    model, law, params, pick, place = arm
    plan = plan_pick_place(law, model, params, pick, place, 0.03, 0.5)
    assert [p.name for p in plan.phases] == ["above", "open", "descend", "close", "lift", "rotate", "carry",
                                             "place", "release"]
    by_name = {p.name: p for p in plan.phases}
    assert by_name["above"].tip_m == pytest.approx(pick + [0, 0, 0.03])
    assert by_name["descend"].tip_m == pytest.approx(pick) and by_name["place"].tip_m == pytest.approx(place)
    assert by_name["close"].gripper_m == params.gripper_limits_m[0]
    assert by_name["release"].gripper_m == params.gripper_limits_m[1] == by_name["open"].gripper_m
    assert by_name["rotate"].rotation_rad == 0.5
    # The object is where the tool centre is at the pick point: its offset's length from the plate.
    assert np.linalg.norm(plan.object_m - pick) == pytest.approx(np.linalg.norm(params.gripper_centre_m), abs=1e-3)


def test_a_target_out_of_reach_or_a_turn_out_of_range_is_refused(arm):
    model, law, params, pick, place = arm
    with pytest.raises(BhaError, match=r"the above target .* mm beyond the model's reach"):
        plan_pick_place(law, model, params, pick, place, 0.5, 0.5)
    with pytest.raises(BhaError, match=r"rotation angle 3 rad not allowed"):
        plan_pick_place(law, model, params, pick, place, 0.03, 3.0)


def test_phase_figures_judge_each_phase_against_its_own_target():
    t = np.arange(0.0, 6.0, 0.01)
    a, b = np.array([0.0, 0.0, 0.25]), np.array([0.05, 0.0, 0.24])
    tip = np.where((t < 3.0)[:, None], a + [0.003, 0.0, 0.0], b + [0.0, 0.0, -0.006])
    spans = [PhaseSpan("first", 0.0, 2.995, a), PhaseSpan("second", 3.0, 5.99, b)]
    first, second = phase_figures(t, tip, spans, tolerance_m=5e-3, window_s=1.0)
    assert (first["error_end_mm"], first["within_tolerance"]) == (3.0, True)
    assert (second["error_end_mm"], second["error_max_last_1s_mm"], second["within_tolerance"]) == (6.0, 6.0, False)
    with pytest.raises(ValueError, match="phase late: no sample within its last 1 s"):
        phase_figures(t, tip, [PhaseSpan("late", 10.0, 11.0, a)], 5e-3, 1.0)
    fig = pick_place_figure(t, tip, np.full(len(t), 0.05), np.zeros(len(t)), spans, 5e-3)
    error_line = fig.axes[0].lines[0].get_ydata()
    assert error_line[0] == pytest.approx(3.0) and error_line[-1] == pytest.approx(6.0)
