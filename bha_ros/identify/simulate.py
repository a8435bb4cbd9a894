"""The model runs identification needs, as plain functions of (parameters, inputs).

Every evaluation goes through `run_task`: a picklable Task in, arrays out, so a local
process pool or a Dask cluster can run them anywhere. This is the one place that calls the
model; a faster or batched model API replaces the two functions below and nothing else.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bha_ros.model.full.model import FullArmModel
from bha_ros.model.full.newton import ConvergenceError
from bha_ros.model.full.params import FullParams
from bha_ros.model.valves import ValveModel


@dataclass(frozen=True)
class Task:
    """One model run.

    kind "static": equilibria at pressures_pa (m, 6), solved in order (each warm-started
        from the previous one).
    kind "response": time response from the equilibrium at pressures_pa[0], driven by
        pressures_pa (n, 6) sampled every params.dt_s.
    kind "valve": the valve model driven by commands pressures_pa (n, 6) every `dt_s`,
        starting at `start_pa`, with valve = (time constant s, rate limit Pa/s).
    """

    kind: str
    params: FullParams | None
    pressures_pa: np.ndarray
    valve: tuple[float, float] = (0.0, 0.0)
    dt_s: float = 0.0
    start_pa: np.ndarray | None = None


@dataclass(frozen=True)
class Prediction:
    """tip_m (k, 3) and bellows_lengths_m (k, 6) of each solve or step, NaN where the
    model found no solution; a valve task fills only pressures_pa (k, 6)."""

    tip_m: np.ndarray
    bellows_lengths_m: np.ndarray
    pressures_pa: np.ndarray | None = None

    def valve_pressures(self) -> np.ndarray:
        """pressures_pa of a valve task's prediction (Pa, (k, 6))."""
        if self.pressures_pa is None:
            raise ValueError("not a valve prediction: it holds no pressures")
        return self.pressures_pa


def run_task(task: Task) -> Prediction:
    """Run one Task (module-level, so process pools and Dask can pickle it)."""
    if task.kind in ("static", "response") and task.params is None:
        raise ValueError(f"a {task.kind} task needs the model parameters")
    if task.kind == "static" and task.params is not None:
        return static_equilibria(task.params, task.pressures_pa)
    if task.kind == "response" and task.params is not None:
        return time_response(task.params, task.pressures_pa)
    if task.kind == "valve":
        return valve_response(task.valve, task.pressures_pa, task.dt_s, task.start_pa)
    raise ValueError(f"unknown task kind {task.kind!r}")


def static_equilibria(params: FullParams, pressures_pa: np.ndarray) -> Prediction:
    model = FullArmModel(params)
    tips, lengths = np.full((len(pressures_pa), 3), np.nan), np.full((len(pressures_pa), 6), np.nan)
    for k, p in enumerate(pressures_pa):
        try:
            snap = model.static(p)
        except ConvergenceError:
            continue  # trial parameters far off: this point counts as a large residual
        tips[k], lengths[k] = snap.tip_position_m, snap.bellows_lengths_m
    return Prediction(tips, lengths)


def time_response(params: FullParams, pressures_pa: np.ndarray) -> Prediction:
    model = FullArmModel(params)
    tips, lengths = np.full((len(pressures_pa), 3), np.nan), np.full((len(pressures_pa), 6), np.nan)
    try:
        snap = model.reset(pressures_pa[0])
        tips[0], lengths[0] = snap.tip_position_m, snap.bellows_lengths_m
        for k in range(1, len(pressures_pa)):
            snap = model.step(pressures_pa[k])
            tips[k], lengths[k] = snap.tip_position_m, snap.bellows_lengths_m
    except ConvergenceError:
        pass  # the rest of the response stays NaN: a large residual
    return Prediction(tips, lengths)


def valve_response(valve: tuple[float, float], commands_pa: np.ndarray, dt_s: float,
                   start_pa: np.ndarray | None) -> Prediction:
    model = ValveModel(commands_pa.shape[1], *valve)
    model.reset(start_pa)
    out = np.array([model.step(c, dt_s) for c in commands_pa])
    empty = np.zeros((len(out), 0))
    return Prediction(empty, empty, out)
