"""Tip position control: model-based feedforward plus Jacobian feedback with integral action.

Feedforward: inverse statics on the controller's own model (which may differ from the
plant), pressures u in [0, u_max] minimising |tip(u) - target|^2 plus a small pull towards
a nominal pressure (the problem has 6 inputs for 3 outputs; the pull picks a well-inflated
solution and makes it unique). If the best tip is farther than `reach_tolerance_m` from
the target, the target is unreachable and the controller goes to that nearest point instead.

Feedback, every period: e = reference - measured tip;
    z <- z + ki dt J+ e,   u = clip(u_ff + kp J+ e + z, 0, u_max),
with J+ the pseudo-inverse of the model's pressure-to-tip Jacobian restricted to the
channels that are not pinned at a limit in the direction the correction pushes
(active-set anti-windup), and z back-calculated so that u_ff + kp J+ e + z never leaves
the limits (no integrator wind-up while saturated).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.optimize import least_squares

from bha_ros.errors import BhaError

PA_PER_BAR = 1e5


class TipModel(Protocol):
    """What the controller needs of a model: static tip and its pressure Jacobian."""

    def static_tip(self, pressures_pa: np.ndarray) -> np.ndarray:
        """(3,) tip position at equilibrium under these pressures, m."""

    def tip_jacobian(self, pressures_pa: np.ndarray) -> np.ndarray:
        """(3, n) derivative of the static tip position by each pressure, m/Pa."""


@dataclass
class ControllerGains:
    """Gains and limits. kp is dimensionless (fraction of the error corrected at once),
    ki in 1/s; pressures in Pa."""

    kp: float = 0.3
    ki: float = 2.0
    max_pressure_pa: float = 1.2e5
    nominal_pressure_pa: float = 0.3e5
    nominal_weight_m_per_bar: float = 1e-4
    reach_tolerance_m: float = 1e-3

    def validate(self) -> None:
        for name in ("kp", "ki", "nominal_weight_m_per_bar", "reach_tolerance_m"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise BhaError(f"controller gain {name}: {v} not allowed: must be finite and >= 0")
        if not 0 < self.max_pressure_pa <= 1.5e5:
            raise BhaError(f"controller max_pressure_pa: {self.max_pressure_pa} not allowed: must be in (0, 150000] Pa")
        if not 0 <= self.nominal_pressure_pa <= self.max_pressure_pa:
            raise BhaError(f"controller nominal_pressure_pa: {self.nominal_pressure_pa} not allowed: "
                           f"must be in [0, max_pressure_pa = {self.max_pressure_pa}]")


@dataclass
class Feedforward:
    """Result of inverse statics for one target."""

    pressures_pa: np.ndarray
    reference_m: np.ndarray     # the point the loop regulates to (target, or nearest reachable)
    model_tip_m: np.ndarray     # the model's tip under pressures_pa
    reachable: bool
    distance_m: float           # model's distance from the target at its best


class TipController:
    """Feedforward + integral feedback on the tip; call `set_target` then `update` each period."""

    def __init__(self, model: TipModel, channels: int, gains: ControllerGains | None = None) -> None:
        self.model = model
        self.channels = channels
        self.gains = gains or ControllerGains()
        self.gains.validate()
        self.ff: Feedforward | None = None
        self.jacobian = np.zeros((3, channels))
        self.integral_pa = np.zeros(channels)
        self.output_pa = np.zeros(channels)
        self.saturated = np.zeros(channels, bool)

    # --- feedforward --------------------------------------------------------------------
    def inverse_statics(self, target_m: np.ndarray, start_pa: np.ndarray | None = None) -> Feedforward:
        g = self.gains
        target = np.asarray(target_m, float)
        if target.shape != (3,) or not np.all(np.isfinite(target)):
            raise BhaError(f"tip target must be 3 finite coordinates in m, got {target_m!r}")
        u_max_bar = g.max_pressure_pa / PA_PER_BAR
        nominal_bar = np.full(self.channels, g.nominal_pressure_pa / PA_PER_BAR)
        w = g.nominal_weight_m_per_bar

        def residual(x_bar):
            tip = self.model.static_tip(x_bar * PA_PER_BAR)
            return np.concatenate([tip - target, w * (x_bar - nominal_bar)])

        def jac(x_bar):
            j = self.model.tip_jacobian(x_bar * PA_PER_BAR) * PA_PER_BAR
            return np.vstack([j, w * np.eye(self.channels)])

        x0 = nominal_bar if start_pa is None else np.clip(np.asarray(start_pa) / PA_PER_BAR, 0, u_max_bar)
        sol = least_squares(residual, x0, jac=jac, bounds=(0.0, u_max_bar), method="trf",
                            xtol=1e-10, ftol=1e-12, gtol=1e-12, max_nfev=60)
        u = sol.x * PA_PER_BAR
        tip = self.model.static_tip(u)
        dist = float(np.linalg.norm(tip - target))
        reachable = dist <= g.reach_tolerance_m
        return Feedforward(u, target.copy() if reachable else tip, tip, reachable, dist)

    def set_target(self, target_m: np.ndarray) -> Feedforward:
        """New target: recompute the feedforward and the Jacobian there; keep the integral
        (it holds the learnt model error, which changes little between nearby targets)."""
        start = self.ff.pressures_pa if self.ff is not None else None
        self.ff = self.inverse_statics(target_m, start)
        self.jacobian = self.model.tip_jacobian(self.ff.pressures_pa)
        return self.ff

    # --- feedback -----------------------------------------------------------------------
    def reset(self) -> None:
        self.integral_pa[:] = 0.0

    def update(self, measured_tip_m: np.ndarray, dt_s: float) -> np.ndarray:
        """One control period: returns the pressures to command, Pa, within [0, max]."""
        if self.ff is None:
            raise BhaError("controller has no target yet")
        g = self.gains
        error = self.ff.reference_m - np.asarray(measured_tip_m, float)
        base = self.ff.pressures_pa + self.integral_pa
        # Channels pinned at a limit stay out of the correction if it pushes them further.
        free = np.ones(self.channels, bool)
        for _ in range(self.channels):
            step = _restricted_pinv(self.jacobian, free) @ error
            pinned = ((base <= 0.0) & (step < 0)) | ((base >= g.max_pressure_pa) & (step > 0))
            if not np.any(pinned & free):
                break
            free &= ~pinned
        self.integral_pa = self.integral_pa + g.ki * dt_s * step
        raw = self.ff.pressures_pa + g.kp * step + self.integral_pa
        out = np.clip(raw, 0.0, g.max_pressure_pa)
        # Back-calculation: the integral absorbs whatever the limits cut off.
        self.integral_pa += out - raw
        self.saturated = (out <= 0.0) | (out >= g.max_pressure_pa)
        self.output_pa = out
        return out.copy()


def _restricted_pinv(jacobian: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Pseudo-inverse using only the free columns (zero rows for pinned channels)."""
    out = np.zeros((jacobian.shape[1], jacobian.shape[0]))
    if np.any(free):
        out[free] = np.linalg.pinv(jacobian[:, free], rcond=1e-6)
    return out
