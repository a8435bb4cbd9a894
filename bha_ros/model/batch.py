"""Many independent simulations in one call: parameter sets x pressure sequences.

For identification (fitting a model's parameters to a recorded run) and for studies that
need thousands of runs. Each simulation is one `model.run` call: the whole time loop runs
compiled (no Python per step; the full model leaves only the rare step its compiled Newton
does not converge to the safeguarded Python path), so a batch costs the sum of its steps.

    from bha_ros.model.batch import simulate_batch
    from bha_ros.model.full import FullArmModel, params_from_config
    base = params_from_config(load_config("config/arm.yaml"))
    models = [FullArmModel(base.scaled(axial_stiffness=k)) for k in (0.9, 1.0, 1.1)]
    result = simulate_batch(models, pressures_pa)        # pressures_pa (steps, 6) or (n, steps, 6)
    result.tip_position_m                                # (n, steps, 3)

Arguments of simulate_batch:
    models: one ArmModel (every pressure sequence runs on it, from rest each time) or a
        sequence of models, one per simulation (e.g. built from parameter sets with
        FullArmModel(params.scaled(...)) or build_model(config, elements_per_bellows=...)).
    pressures_pa: (steps, 6) one sequence for every model, or (n, steps, 6) one per
        simulation; step k of a simulation runs at its row k, gauge Pa (dt: each model's
        dt_s, from its config or `build_model(..., dt_s=...)`).
    tip_wrench: None or (6,) force N, moment N m, the same on every step and simulation.
    start_pa: None (rest, undeformed or at zero pressure) or (6,) or (n, 6): each run starts
        from the static equilibrium at these pressures (ArmModel.reset).

Result (BatchResult), arrays over simulations, steps:
    time_s (steps,); tip_position_m (n, steps, 3); tip_rotation (n, steps, 3, 3);
    bellows_lengths_m (n, steps, 6); errors: list of n, None or the one-line reason a
    simulation stopped (a state outside the model's bounds, Newton failure); its rows from
    the failing step on are NaN, so a fit sees a failed parameter set as missing data.

The models are reset (state and time) by every run; a model of the list is used once.
Simulations run one after another in this process (use processes, as `bha identify
--workers` does, to spread a batch over cores).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bha_ros.errors import BhaError
from bha_ros.model.full.newton import ConvergenceError
from bha_ros.model.health import NumericalFault
from bha_ros.model.interface import ArmModel


@dataclass
class BatchResult:
    """Outputs of simulate_batch (see the module docstring)."""

    time_s: np.ndarray
    tip_position_m: np.ndarray
    tip_rotation: np.ndarray
    bellows_lengths_m: np.ndarray
    errors: list[str | None]


def simulate_batch(models: ArmModel | Sequence[ArmModel], pressures_pa: np.ndarray,
                   tip_wrench: np.ndarray | None = None, start_pa: np.ndarray | None = None) -> BatchResult:
    """Run every simulation of the batch; see the module docstring.

    Raises:
        BhaError: the shapes do not fit (which argument, which shape), or an input value
            is not allowed (raised before any simulation runs).
    """
    p = np.asarray(pressures_pa, dtype=float)
    if p.ndim not in (2, 3) or p.shape[-1] != 6 or p.shape[-2] == 0:
        raise BhaError(f"pressures_pa must be (steps, 6) or (simulations, steps, 6), got shape {p.shape}")
    many = not isinstance(models, ArmModel)
    model_list = [models] if isinstance(models, ArmModel) else list(models)
    n = len(model_list) if many else (p.shape[0] if p.ndim == 3 else 1)
    if many and p.ndim == 3 and p.shape[0] != n:
        raise BhaError(f"pressures_pa has {p.shape[0]} sequences for {n} models")
    if n == 0:
        raise BhaError("a batch needs at least one simulation")
    steps = p.shape[-2]
    starts = None if start_pa is None else np.broadcast_to(np.asarray(start_pa, dtype=float), (n, 6))
    dts = {m.dt_s for m in model_list}
    if len(dts) != 1:
        raise BhaError(f"the models of a batch must share one time step, got {sorted(dts)} s")
    out = BatchResult(time_s=dts.pop() * np.arange(1, steps + 1),
                      tip_position_m=np.full((n, steps, 3), np.nan),
                      tip_rotation=np.full((n, steps, 3, 3), np.nan),
                      bellows_lengths_m=np.full((n, steps, 6), np.nan), errors=[None] * n)
    for model in model_list:
        low, high = model.pressure_range_pa
        if not (np.isfinite(p).all() and p.min() >= low and p.max() <= high):
            raise BhaError(f"pressures_pa must be finite and within {low:g}..{high:g} Pa for this model, "
                           f"got {p.min():g}..{p.max():g} Pa")
        if tip_wrench is not None:
            model.check_tip_wrench(np.asarray(tip_wrench, dtype=float))
    for i in range(n):
        model = model_list[i] if many else model_list[0]
        sequence = p[i] if p.ndim == 3 else p
        model.reset(None if starts is None else starts[i])
        try:
            run = model.run(sequence, tip_wrench)
        except (NumericalFault, ConvergenceError) as exc:
            out.errors[i] = str(exc)
            done = int(round((model.snapshot().time_s) / model.dt_s))  # the steps kept
            if done:
                # the run up to the failure, again (deterministic): its outputs
                model.reset(None if starts is None else starts[i])
                run = model.run(sequence[:done], tip_wrench)
            else:
                continue
        k = len(run.time_s)
        out.tip_position_m[i, :k] = run.tip_position_m
        out.tip_rotation[i, :k] = run.tip_rotation
        out.bellows_lengths_m[i, :k] = run.bellows_lengths_m
    return out
