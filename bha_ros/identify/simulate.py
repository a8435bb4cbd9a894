"""The model runs identification needs, as plain functions of (parameters, inputs).

Every evaluation goes through `run_tasks`: a list of picklable Tasks in (one worker's share
of a batch), arrays out, so a local process pool or a Dask cluster can run them anywhere.
The time responses of a list run through the batch API (model.batch.simulate_batch: each
whole response one compiled run, no Python per step), grouped by length. This is the one
place that calls the model.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bha_ros.model.banded import njit
from bha_ros.model.batch import simulate_batch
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


def run_tasks(tasks: Sequence[Task]) -> list[Prediction]:
    """Run a list of Tasks, Predictions in the same order (module-level, so process pools
    and Dask can pickle it). The responses of equal length run as one simulate_batch call."""
    out: list[Prediction | None] = [None] * len(tasks)
    responses: dict[int, list[tuple[int, FullParams]]] = {}  # by length: (task, parameters)
    valves: dict[int, list[int]] = {}  # by command array
    for i, task in enumerate(tasks):
        if task.kind in ("static", "response") and task.params is None:
            raise ValueError(f"a {task.kind} task needs the model parameters")
        if task.kind == "static" and task.params is not None:
            out[i] = static_equilibria(task.params, task.pressures_pa)
        elif task.kind == "response" and task.params is not None:
            responses.setdefault(len(task.pressures_pa), []).append((i, task.params))
        elif task.kind == "valve":
            valves.setdefault(id(task.pressures_pa), []).append(i)
        else:
            raise ValueError(f"unknown task kind {task.kind!r}")
    for indices in valves.values():
        first = tasks[indices[0]]
        alike = [i for i in indices if tasks[i].dt_s == first.dt_s
                 and _same(tasks[i].start_pa, first.start_pa)]
        for i, prediction in zip(alike, valve_responses([tasks[i].valve for i in alike], first.pressures_pa,
                                                        first.dt_s, first.start_pa)):
            out[i] = prediction
        for i in set(indices) - set(alike):
            out[i] = valve_response(tasks[i].valve, tasks[i].pressures_pa, tasks[i].dt_s, tasks[i].start_pa)
    for group in responses.values():
        predictions = time_responses([p for _, p in group], [tasks[i].pressures_pa for i, _ in group])
        for (i, _), prediction in zip(group, predictions):
            out[i] = prediction
    return [p for p in out if p is not None]


@njit(cache=True)
def _valve_steps(commands, decay, cap, p, out):
    """out[j, k] <- p[j] after step k of valve j (p updated in place): ValveModel.step's
    operations in its order, so the same numbers (compiled: one step costs nanoseconds)."""
    for k in range(commands.shape[0]):
        for j in range(p.shape[0]):
            for c in range(p.shape[1]):
                delta = commands[k, c] + (p[j, c] - commands[k, c]) * decay[j] - p[j, c]
                p[j, c] += min(max(delta, -cap[j]), cap[j])
                out[j, k, c] = p[j, c]


def _same(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    return (a is None and b is None) or (a is not None and b is not None and np.array_equal(a, b))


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
    """The response to pressures_pa (n, 6) from the equilibrium at its first row."""
    return time_responses([params], [pressures_pa])[0]


def time_responses(params: Sequence[FullParams], pressures_pa: Sequence[np.ndarray]) -> list[Prediction]:
    """time_response of each (parameters, pressures) pair; the pressure sequences of one
    call have one length. Row 0 of each is the equilibrium at its first pressures, the rest
    one simulate_batch run of all (a response that fails stays NaN from there on)."""
    steps = len(pressures_pa[0])
    models: list[tuple[int, FullArmModel]] = []  # (response, its model) of those that start
    sequences, out = [], []
    for p, u in zip(params, pressures_pa):
        tips, lengths = np.full((steps, 3), np.nan), np.full((steps, 6), np.nan)
        out.append(Prediction(tips, lengths))
        model = FullArmModel(p)
        try:
            snap = model.reset(u[0])
        except ConvergenceError:
            continue  # no equilibrium to start from: all NaN, a large residual
        tips[0], lengths[0] = snap.tip_position_m, snap.bellows_lengths_m
        if steps > 1:
            models.append((len(out) - 1, model))
            sequences.append(u)
    if models:
        batch = simulate_batch([m for _, m in models], np.stack([u[1:] for u in sequences]),
                               start_pa=np.stack([u[0] for u in sequences]))
        for k, (i, _) in enumerate(models):
            out[i].tip_m[1:] = batch.tip_position_m[k]
            out[i].bellows_lengths_m[1:] = batch.bellows_lengths_m[k]
    return out


def valve_response(valve: tuple[float, float], commands_pa: np.ndarray, dt_s: float,
                   start_pa: np.ndarray | None) -> Prediction:
    model = ValveModel(commands_pa.shape[1], *valve)
    model.reset(start_pa)
    out = np.array([model.step(c, dt_s) for c in commands_pa])
    empty = np.zeros((len(out), 0))
    return Prediction(empty, empty, out)


def valve_responses(valves: Sequence[tuple[float, float]], commands_pa: np.ndarray, dt_s: float,
                    start_pa: np.ndarray | None) -> list[Prediction]:
    """valve_response of each (time constant s, rate limit Pa/s) for the same commands:
    ValveModel's step (lag integrated exactly, then the rate cap) for all of them in one
    loop over the steps, a row per valve pair (test_identify checks it against ValveModel)."""
    if any(tau < 0 or rate < 0 for tau, rate in valves):
        raise ValueError(f"valve time constants and rate limits must be >= 0, got {list(valves)}")
    n = len(valves)
    decay = np.array([float(np.exp(-dt_s / tau)) if tau > 0 else 0.0 for tau, _ in valves])
    cap = np.array([rate * dt_s if rate > 0 else np.inf for _, rate in valves])
    p = np.zeros((n, commands_pa.shape[1])) if start_pa is None else np.tile(np.asarray(start_pa, float), (n, 1))
    out = np.empty((n, len(commands_pa), commands_pa.shape[1]))
    _valve_steps(np.ascontiguousarray(commands_pa, dtype=float), decay, cap, p, out)
    empty = np.zeros((len(commands_pa), 0))
    return [Prediction(empty, empty, o) for o in out]
