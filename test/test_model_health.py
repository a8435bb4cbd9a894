"""Numerical health of the models, property-tested: whatever wrenches and pressure sequences
arrive, a model either returns a finite state inside its bounds or raises a BhaError and
keeps its last good state; loads outside the documented range are refused up front."""
from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bha_ros.errors import BhaError
from bha_ros.model import health
from bha_ros.model.build import build_model
from bha_ros.model.health import NumericalFault

PROPERTY = settings(derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow])
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True)
WRENCH = st.lists(ANY_FLOAT | st.floats(-200.0, 200.0), min_size=6, max_size=6)


@functools.cache
def _model(config: str):
    return build_model(config)


def _snapshot_is_sound(snap) -> bool:
    arrays = [snap.pressures_pa, snap.bellows_lengths_m, snap.plate_poses, snap.tip_velocity,
              *snap.node_positions_m]
    return all(np.isfinite(a).all() for a in arrays) and math.isfinite(snap.time_s)


def _same_state(a, b) -> bool:
    return a.time_s == b.time_s and np.array_equal(a.plate_poses, b.plate_poses)


@PROPERTY
@given(WRENCH)
def test_a_wrench_is_taken_only_when_finite_and_within_its_limits(values):
    finite = all(math.isfinite(v) for v in values)
    within = finite and (math.hypot(*values[:3]) <= health.TIP_FORCE_LIMIT_N
                         and math.hypot(*values[3:]) <= health.TIP_MOMENT_LIMIT_NM)
    if within:
        assert np.array_equal(health.check_tip_wrench(values), values)
    else:
        with pytest.raises(BhaError, match="tip (wrench|force|moment)"):
            health.check_tip_wrench(values)


@pytest.mark.parametrize("config", ["config/arm.yaml", "config/paper.yaml"])
def test_a_huge_wrench_is_refused_and_leaves_the_state_as_it_was(config):
    model = _model(config)
    model.reset()
    before = model.snapshot()
    for wrench in ([1e308, 0, 0, 0, 0, 0], [0, 0, 0, 0, 1e9, 0], [150.0, 0, 0, 0, 0, 0]):
        with pytest.raises(BhaError, match="not allowed"):
            model.step(np.zeros(6), np.array(wrench))
        with pytest.raises(BhaError, match="not allowed"):
            model.static(np.zeros(6), np.array(wrench))
    assert _same_state(model.snapshot(), before)


def test_the_models_state_their_pressure_range():
    assert _model("config/arm.yaml").pressure_range_pa == (0.0, 150000.0)
    assert _model("config/paper.yaml").pressure_range_pa == (0.0, math.inf)


def _sequence(max_pressure_pa: float, planar: bool, length: int):
    pressures = st.lists(st.floats(0.0, max_pressure_pa), min_size=6, max_size=6)
    force = st.floats(-health.TIP_FORCE_LIMIT_N / 2, health.TIP_FORCE_LIMIT_N / 2)
    moment = st.floats(-health.TIP_MOMENT_LIMIT_NM / 2, health.TIP_MOMENT_LIMIT_NM / 2)
    if planar:
        wrench = st.tuples(force, moment).map(lambda fm: [fm[0], 0.0, 0.0, 0.0, fm[1], 0.0])
    else:
        wrench = st.tuples(force, force, force, moment, moment, moment).map(list)
    return st.lists(st.tuples(pressures, wrench | st.just([0.0] * 6)), min_size=1, max_size=length)


def _run_checked(model, sequence) -> None:
    """Every step returns a sound state or raises BhaError leaving the last good one."""
    last = model.reset()
    assert _snapshot_is_sound(last)
    for pressures, wrench in sequence:
        try:
            snap = model.step(np.array(pressures), np.array(wrench))
        except BhaError:
            assert _same_state(model.snapshot(), last)
            assert _snapshot_is_sound(model.snapshot())
            assert _snapshot_is_sound(model.reset())  # reset recovers
            return
        assert _snapshot_is_sound(snap)
        last = snap


@settings(PROPERTY, max_examples=60)
@given(_sequence(150000.0, planar=True, length=40))
def test_paper_model_never_returns_a_bad_state(sequence):
    _run_checked(_model("config/paper.yaml"), sequence)


@settings(PROPERTY, max_examples=15)
@given(_sequence(150000.0, planar=False, length=8))
def test_full_model_never_returns_a_bad_state(sequence):
    _run_checked(_model("config/arm.yaml"), sequence)


def test_a_load_the_paper_model_cannot_represent_stops_the_step_with_the_cause():
    # 90 N at the tip of the linear model: metres of deflection within a few hundred steps
    model = _model("config/paper.yaml")
    model.reset()
    with pytest.raises(NumericalFault, match="outside the model's bounds") as info:
        for _ in range(2000):
            model.step(np.zeros(6), np.array([90.0, 0, 0, 0, 0, 0]))
    assert "time step at t =" in str(info.value)
    assert _snapshot_is_sound(model.snapshot())
    with pytest.raises(NumericalFault, match="outside the model's bounds"):
        model.static(np.zeros(6), np.array([90.0, 0, 0, 0, 0, 0]))


@pytest.mark.parametrize("path", ["compiled", "substeps"])
def test_a_non_finite_state_is_refused_by_the_full_model(monkeypatch, path):
    """A step ending in a NaN velocity raises and keeps the last good state, whether the
    step was the one compiled call (its state check inside) or the substep path."""
    from bha_ros.model.full import kernel
    from bha_ros.model.full import model as full_model

    model = _model("config/arm.yaml")
    model.reset()
    before = model.snapshot()
    if path == "compiled":
        real_kernel = full_model.step_and_snapshot

        def poisoned_kernel(*args):
            ok, x, q, v, *rest = real_kernel(*args)
            v = v.copy()
            v[3] = np.nan
            mesh, shown = args[3], args[-1]
            rest[3] = kernel.state_extremes(x, q, v, mesh[0], mesh[1], shown[0])
            return (ok, x, q, v, *rest)

        monkeypatch.setattr(full_model, "step_and_snapshot", poisoned_kernel)
    else:
        real = model._substep

        def poisoned(state, p, w, dt, compiled=True):
            out = real(state, p, w, dt, compiled)
            v = out.v.copy()
            v[3] = np.nan
            return out._replace(v=v)

        monkeypatch.setattr(model, "_substep", poisoned)
        monkeypatch.setattr(model.structure, "compiled", False)
    with pytest.raises(NumericalFault, match="velocities not finite"):
        model.step(np.zeros(6))
    monkeypatch.undo()
    assert _same_state(model.snapshot(), before)
