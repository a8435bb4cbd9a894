"""The identification pipeline: recording + starting parameters -> fitted parameters.

Stages run in order (those with no parameter asked for are skipped): valve (measured
against commanded pressures: cheap, no arm model), static (the settled holds, one static
solve per hold and parameter set), dynamic (time responses from settled holds, driven by the
measured pressures, with the static parameters fixed at their fitted values).
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from bha_ros.errors import BhaError
from bha_ros.identify.fit import StageFit, fit_stage
from bha_ros.identify.parameters import Fittable, field_value, with_factors
from bha_ros.identify.recording import Recording
from bha_ros.identify.segments import (
    DynamicSegment,
    StaticPoint,
    dead_time_steps,
    delayed,
    dynamic_segments,
    estimated_pressures,
    static_points,
    valve_data,
)
from bha_ros.identify.simulate import Task
from bha_ros.model.full.params import FullParams

# Static points per task: fixed (not per worker), so results do not depend on --workers.
_POINTS_PER_TASK = 6
# Factors tried on each dynamic parameter before the local fit (see fit_stage).
_DYNAMIC_SCAN = (0.4, 0.6, 0.8, 1.0, 1.25, 1.6, 2.5)
# Scaled residual standing in for a model run that found no equilibrium (1000 sigma).
_FAILED_RESIDUAL = 1e3


@dataclass(frozen=True)
class Options:
    """Noise levels (they scale the residuals), data selection and the identifiability limit."""

    measurement_noise_m: float = 1e-3      # tip position or bellows length, one sigma
    pressure_noise_pa: float = 1e3
    max_rel_error: float = 0.1
    min_hold_s: float = 2.0
    average_s: float = 1.0
    settle_tol_m: float = 2e-3
    dynamic_budget_s: float = 30.0
    max_segment_s: float = 6.0
    slew_rate_pa_s: float = 1e6            # the gateway's, when the bag lacks its output

    def check(self) -> None:
        for name, value in vars(self).items():
            if not (math.isfinite(value) and value > 0):
                raise BhaError(f"identification option {name} = {value!r} not allowed: must be a number > 0")


@dataclass
class Result:
    """Fitted parameters, each stage's fit, and the data they were fitted to."""

    params: FullParams
    valve: tuple[float, float]
    stages: list[StageFit] = field(default_factory=list)
    static_points: list[StaticPoint] = field(default_factory=list)
    unsettled_holds: int = 0
    segments: list[DynamicSegment] = field(default_factory=list)
    valve_samples: int = 0
    dead_time_s: float = 0.0


def identify(rec: Recording, start: FullParams, start_valve: tuple[float, float], fits: Sequence[Fittable],
             evaluator, options: Options = Options(),
             progress: Callable[[str], None] = lambda s: None, quiet: bool = True) -> Result:
    """Fit `fits` to `rec`, starting from `start` and `start_valve` (time constant s, rate
    limit Pa/s); `progress` gets a line per step, and unless `quiet` a bar per stage counts
    its model evaluations on a terminal.

    Raises:
        BhaError: a starting value is 0 (no factor can move it), or the data lack what a
            stage needs (no settled hold, no dynamic stretch).
    """
    options.check()
    for f in fits:
        value = _start_value(f, start, start_valve)
        if not np.all(np.asarray(value) > 0):
            raise BhaError(f"--fit {f.name}: its starting value {value} {f.unit} is 0; the fit scales the "
                           f"starting value, so set a rough positive guess for {' and '.join(f.config_keys)} first")
    result = Result(start, start_valve)
    by_stage = {s: [f.name for f in fits if f.stage == s] for s in ("valve", "static", "dynamic")}
    needs_points = bool(by_stage["static"] or by_stage["dynamic"])
    if needs_points:
        result.static_points, result.unsettled_holds = static_points(
            rec, min_hold_s=options.min_hold_s, average_s=options.average_s, settle_tol_m=options.settle_tol_m)
        progress(f"data: {len(result.static_points)} settled holds ({result.unsettled_holds} holds not settled)")
        if not result.static_points:
            raise BhaError(f"bag {rec.bag}: no settled hold of at least {options.min_hold_s:g} s (set-point constant, "
                           f"measurement spread below {options.settle_tol_m * 1e3:g} mm); record a staircase "
                           "with `bha excite`")

    delay_steps = 0.0
    if by_stage["valve"] or by_stage["dynamic"]:
        commands, measured, p0, dt = valve_data(rec, options.slew_rate_pa_s)
        delay_steps = dead_time_steps(commands, measured, p0, dt, start_valve)
        commands = delayed(commands, delay_steps)
        result.dead_time_s = delay_steps * dt
        result.valve_samples = len(measured)
        progress(f"data: measured pressures lag the commands by a dead time of {delay_steps:g} samples "
                 f"({result.dead_time_s * 1e3:.0f} ms) beyond the valve model")
    if by_stage["valve"]:
        names = by_stage["valve"]

        def valve_residuals(xs):
            tasks = [Task("valve", None, commands, valve=_valve_with(start_valve, names, x), dt_s=dt, start_pa=p0)
                     for x in xs]
            return [(p.pressures_pa - measured).ravel() / options.pressure_noise_pa for p in evaluator.map(tasks)]

        fit = fit_stage("valve", names, valve_residuals, max_rel_error=options.max_rel_error, progress=progress,
                        quiet=quiet)
        result.stages.append(fit)
        result.valve = _valve_with(start_valve, names, np.log([fit.factors().get(n, 1.0) for n in names]))

    if by_stage["static"]:
        names = by_stage["static"]
        points = result.static_points
        pressures = np.array([p.pressure_pa for p in points])
        measured = np.array([p.measured for p in points])
        chunks = [pressures[i:i + _POINTS_PER_TASK] for i in range(0, len(points), _POINTS_PER_TASK)]

        def static_residuals(xs):
            tasks = [Task("static", _with(start, names, x), c) for x in xs for c in chunks]
            preds = evaluator.map(tasks)
            out = []
            for k in range(len(xs)):
                part = preds[k * len(chunks):(k + 1) * len(chunks)]
                out.append(_scaled(np.vstack([_measure(p, rec.measure) for p in part]), measured,
                                   options.measurement_noise_m))
            return out

        fit = fit_stage("static", names, static_residuals, max_rel_error=options.max_rel_error, progress=progress,
                        quiet=quiet)
        result.stages.append(fit)
        result.params = with_factors(result.params, fit.factors())

    if by_stage["dynamic"]:
        names = by_stage["dynamic"]
        pressure = estimated_pressures(rec, result.valve, options.slew_rate_pa_s, delay_steps)
        result.segments = dynamic_segments(rec, result.static_points, result.params.dt_s,
                                           options.dynamic_budget_s, options.max_segment_s, pressure)
        if not result.segments:
            raise BhaError(f"bag {rec.bag}: no stretch of motion after a settled hold to fit "
                           f"{', '.join(names)} to; record steps or multisines (`bha excite`)")
        progress(f"data: {len(result.segments)} dynamic stretch(es), "
                 f"{sum(s.times_s[-1] - s.times_s[0] for s in result.segments):.1f} s in all")
        base = result.params
        inputs = [np.vstack([s.start_pa, s.pressures_pa[1:]]) for s in result.segments]
        measured = np.vstack([s.measured for s in result.segments])

        def dynamic_residuals(xs):
            tasks = [Task("response", _with(base, names, x), u) for x in xs for u in inputs]
            preds = evaluator.map(tasks)
            n = len(inputs)
            return [_scaled(np.vstack([_measure(p, rec.measure) for p in preds[k * n:(k + 1) * n]]), measured,
                            options.measurement_noise_m) for k in range(len(xs))]

        fit = fit_stage("dynamic", names, dynamic_residuals, max_rel_error=options.max_rel_error,
                        scan=_DYNAMIC_SCAN, progress=progress, quiet=quiet)
        result.stages.append(fit)
        result.params = with_factors(result.params, fit.factors())
    return result


def _start_value(f: Fittable, params: FullParams, valve: tuple[float, float]):
    if f.stage == "valve":
        return valve[0] if f.name == "valve_time_constant" else valve[1]
    return [field_value(params, field) for field in f.fields]


def _with(params: FullParams, names: Sequence[str], x: np.ndarray) -> FullParams:
    return with_factors(params, {n: math.exp(v) for n, v in zip(names, x)})


def _valve_with(valve: tuple[float, float], names: Sequence[str], x) -> tuple[float, float]:
    f = {n: math.exp(v) for n, v in zip(names, x)}
    return (valve[0] * f.get("valve_time_constant", 1.0), valve[1] * f.get("valve_rate_limit", 1.0))


def _measure(pred, measure: str) -> np.ndarray:
    return pred.tip_m if measure == "tip" else pred.bellows_lengths_m


def _scaled(predicted: np.ndarray, measured: np.ndarray, sigma: float) -> np.ndarray:
    r = (predicted - measured) / sigma
    return np.where(np.isfinite(r), r, _FAILED_RESIDUAL).ravel()


def with_mesh(params: FullParams, elements_per_bellows: int | None) -> FullParams:
    """`params` with another FE mesh (a coarse mesh makes a trial fit faster)."""
    return params if elements_per_bellows is None else replace(params, elements_per_bellows=elements_per_bellows)
