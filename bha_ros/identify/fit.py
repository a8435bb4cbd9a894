"""Nonlinear least squares on log-factors, with standard errors and an identifiability
verdict for every parameter.

Residuals are measurement errors divided by the measurement noise (so they are unit-free
and a perfect fit of noisy data has RMS 1). The fit runs scipy's least_squares (trust
region reflective, bounds: factors 1/5 to 5) on x = log(factor); the Jacobian is taken by
forward differences, all columns in one batch so they run in parallel.

Standard errors: cov(x) = s^2 (J^T J)^-1 at the solution, with s^2 the residual variance
but at least 1 (the noise the residuals were scaled by: noise-free data do not make a
parameter better determined than the sensors could). The standard error of log(factor) is
the relative standard error of the value. A parameter is not identifiable when the data do
not depend on it, or when its relative standard error exceeds `max_rel_error`; the worst
such parameter is then fixed at its starting value and the rest refitted, until every one
left is identifiable. Its value is never reported.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares
from tqdm import tqdm

from bha_ros.progress import bar

ResidualBatch = Callable[[list[np.ndarray]], list[np.ndarray]]
FACTOR_BOUND = 5.0
# A Jacobian column this small (relative to the largest) means "no effect on the data"
# (what is left is the solver's round-off in the finite differences).
_NO_EFFECT = 1e-4


@dataclass
class Estimate:
    """The result for one parameter: factor on the starting value and its relative
    standard error (None when not identifiable, with the reason)."""

    name: str
    factor: float | None
    rel_std_error: float | None
    reason: str = ""

    @property
    def identifiable(self) -> bool:
        return self.factor is not None


@dataclass
class StageFit:
    """One stage's fit: estimates in the order asked, RMS of the scaled residuals before
    and after, correlation of the identifiable ones, condition number of their scaled
    Jacobian, and the number of model evaluations (parameter sets)."""

    stage: str
    estimates: list[Estimate]
    rms_before: float
    rms_after: float
    correlation: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    condition: float = 1.0
    evaluations: int = 0

    def factors(self) -> dict[str, float]:
        """Factors of the identifiable parameters."""
        return {e.name: e.factor for e in self.estimates if e.factor is not None}


def fit_stage(stage: str, names: Sequence[str], residuals: ResidualBatch, *, max_rel_error: float = 0.1,
              fd_step: float = 1e-3, scan: Sequence[float] = (),
              progress: Callable[[str], None] = lambda s: None, quiet: bool = True) -> StageFit:
    """Fit the factors of `names`; `residuals(list of x)` returns the scaled residual vector
    for each full x (log-factors of every name, in order).

    `scan`: factors tried along each parameter in turn before the local fit starts from the
    best point found (time responses of a lightly damped arm have local minima; a coarse
    scan finds the right valley). Unless `quiet`, a bar on a terminal counts the model
    evaluations (their number is not known beforehand)."""
    with bar(None, f"bha identify: {stage} fit", "evaluation", quiet=quiet) as evaluated:
        return _fit_stage(stage, names, residuals, max_rel_error, fd_step, scan, progress, evaluated)


def _fit_stage(stage: str, names: Sequence[str], residuals: ResidualBatch, max_rel_error: float, fd_step: float,
               scan: Sequence[float], progress: Callable[[str], None], evaluated: tqdm) -> StageFit:
    n = len(names)
    counter = {"evaluations": 0}
    x_full = np.zeros(n)
    active = list(range(n))
    dropped: dict[int, str] = {}

    def full(x_active: np.ndarray) -> np.ndarray:
        x = np.zeros(n)
        x[active] = x_active
        return x

    cache: dict[bytes, np.ndarray] = {}

    def batch(xs: list[np.ndarray]) -> list[np.ndarray]:
        todo = [x for x in xs if x.tobytes() not in cache]
        if todo:
            for x, r in zip(todo, residuals(todo)):
                cache[x.tobytes()] = r
            counter["evaluations"] += len(todo)
            evaluated.update(len(todo))
        return [cache[x.tobytes()] for x in xs]

    r0 = batch([x_full])[0]
    rms_before = _rms(r0)
    progress(f"{stage}: start, RMS scaled residual {rms_before:.4g} ({len(r0)} residuals)")
    for i in range(n) if scan else ():
        trials = []
        for factor in scan:
            x = x_full.copy()
            x[i] = math.log(factor)
            trials.append(x)
        costs = [_rms(r) for r in batch(trials)]
        best = int(np.argmin(costs))
        if costs[best] < _rms(batch([x_full])[0]):
            x_full = trials[best]
        progress(f"{stage}: scan of {names[i]} over x{scan[0]:g}..x{scan[-1]:g}: best x{math.exp(x_full[i]):g} "
                 f"(RMS {min(costs):.4g})")
    result = StageFit(stage, [], rms_before, rms_before)
    while active:
        def fun(xa: np.ndarray) -> np.ndarray:
            r = batch([full(xa)])[0]
            shown = ", ".join(f"{names[i]} x{math.exp(v):.4f}" for i, v in zip(active, xa))
            progress(f"{stage}: evaluation {counter['evaluations']}, RMS {_rms(r):.4g}  ({shown})")
            return r

        def jac(xa: np.ndarray) -> np.ndarray:
            base = batch([full(xa)])[0]
            steps = [full(xa + fd_step * np.eye(len(active))[j]) for j in range(len(active))]
            cols = batch(steps)
            return np.column_stack([(c - base) / fd_step for c in cols])

        bound = math.log(FACTOR_BOUND)
        sol = least_squares(fun, x_full[active], jac=jac, bounds=(-bound, bound), method="trf",
                            x_scale=1.0, xtol=1e-6, ftol=1e-8, gtol=1e-8, max_nfev=50)
        x_full = full(sol.x)
        j = jac(sol.x)
        r = batch([x_full])[0]
        se, corr, cond, effect = _covariance(j, r)
        bad = [k for k in range(len(active)) if effect[k] < _NO_EFFECT or not se[k] <= max_rel_error]
        if not bad:
            result = StageFit(stage, [], rms_before, _rms(r), corr, cond)
            estimates = {i: Estimate(names[i], math.exp(x_full[i]), float(se[k])) for k, i in enumerate(active)}
            break
        worst = max(bad, key=lambda k: math.inf if effect[k] < _NO_EFFECT else se[k])
        dropped[active[worst]] = _reason(worst, se, corr, effect, [names[i] for i in active])
        progress(f"{stage}: {names[active[worst]]} is not identifiable from these data "
                 f"({dropped[active[worst]]}); fixed at its starting value, refitting the rest")
        x_full[active[worst]] = 0.0
        active.pop(worst)
    else:
        estimates = {}
        result = StageFit(stage, [], rms_before, _rms(batch([x_full])[0]))
    result.estimates = [estimates.get(i) or Estimate(names[i], None, None, dropped[i]) for i in range(n)]
    result.evaluations = counter["evaluations"]
    progress(f"{stage}: done after {result.evaluations} model evaluations, RMS {result.rms_after:.4g}")
    return result


def _rms(r: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(r))))


def _covariance(j: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """(relative standard errors, correlation, condition of the column-scaled Jacobian,
    column norms relative to the largest)."""
    m, n = j.shape
    norms = np.linalg.norm(j, axis=0)
    effect = norms / max(norms.max(), 1e-300)
    scale = np.where(norms > 0, norms, 1.0)
    jn = j / scale
    sv = np.linalg.svd(jn, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    s2 = max(1.0, float(r @ r) / max(1, m - n))
    with np.errstate(divide="ignore", invalid="ignore"):
        cov_n = s2 * np.linalg.pinv(jn.T @ jn, rcond=1e-14, hermitian=True)
        cov = cov_n / np.outer(scale, scale)
        se = np.sqrt(np.diag(cov))
        d = np.sqrt(np.diag(cov_n))
        corr = cov_n / np.outer(d, d)
    if not math.isfinite(cond) or cond > 1e12:
        se = np.where(np.isfinite(se), se, math.inf)
    return se, corr, cond, effect


def _reason(k: int, se: np.ndarray, corr: np.ndarray, effect: np.ndarray, names: list[str]) -> str:
    if effect[k] < _NO_EFFECT:
        return f"the measurements do not change with it (sensitivity {effect[k]:.1g} of the strongest parameter's)"
    text = f"determined only to +/-{100 * se[k]:.0f} %"
    others = [(abs(corr[k, i]), i) for i in range(len(names)) if i != k and np.isfinite(corr[k, i])]
    if others:
        c, i = max(others)
        text += f"; correlation {corr[k, i]:+.3f} with {names[i]}"
    return text
