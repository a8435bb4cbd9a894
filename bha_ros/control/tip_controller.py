"""Tip position control: model-based feedforward plus Jacobian feedback with integral action.

Feedforward: inverse statics on the controller's own model (which may differ from the
plant), pressures u in [0, u_max] minimising |tip(u) - target|^2 plus a small pull towards
a nominal pressure (the problem has 6 inputs for 3 outputs; the pull picks a well-inflated
solution and makes it unique). If the best tip is farther than `reach_tolerance_m` from
the target, the target is unreachable and the controller goes to that nearest point instead.

A new target does not step the pressures: the reference moves from the old to the new one
along the straight line between them, on a minimum-jerk profile over `transition_s`,
because a pressure step makes the lightly damped trunk swing by many centimetres (and,
under gravity, can fold it over). The feedforward follows that line: one damped
Gauss-Newton step of inverse statics a period from the last period's pressures (the path's
points are a few millimetres apart), with the redundant directions (the Jacobian's null
space) pulled along the minimum-jerk blend of the old and the new feedforward pressures,
so the path ends on the target's own solution. (A blend of the pressures alone moves the
model's tip along a curve: up to 40 mm below the line on a 200 mm sideways move.)

Feedback, every period, on the tip measurement low-pass filtered with `filter_s` (the
trunk's first modes, about 3 Hz, must not be fed back at full gain): e = reference(t -
feedback_delay_s) - tip_f, against the reference as it was `feedback_delay_s` ago, the time
a command takes to show in the measured tip (valves, sensors, estimator, transport): against
the present reference the integral would gather the measurement's lag over every move and
give it back as an overshoot of about ki * lag of the step (10-20 % at ki 2 /s and
0.05-0.1 s of lag). A delay too short by d leaves an overshoot of about ki * d of the step;
one too long only slows the approach, hence the default 0.15 s, above the lag of the pure
chain (about 0.1 s) and of the graph on a loaded machine (0.12-0.13 s, docs/validation.md),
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
from scipy.optimize import least_squares, lsq_linear

from bha_ros.command.slew import DEFAULT_SLEW_RATE_PA_PER_S
from bha_ros.control.laws import CONTROL_LAWS
from bha_ros.control.mpc import PredictiveLaw
from bha_ros.errors import BhaError
from bha_ros.units import HARDWARE_MAX_PRESSURE_PA, PA_PER_BAR


class TipModel(Protocol):
    """What the controller needs of a model: static tip and its pressure Jacobian."""

    def static_tip(self, pressures_pa: np.ndarray) -> np.ndarray:
        """(3,) tip position at equilibrium under these pressures, m."""

    def tip_jacobian(self, pressures_pa: np.ndarray) -> np.ndarray:
        """(3, n) derivative of the static tip position by each pressure, m/Pa."""


# Low-pass on an estimated tip (the estimator's, which filters the pots already), s: none.
# Each filter's lag adds to the estimator's and the sensors' (docs/validation.md, "Delays in
# the loop"); the trunk's modes are filtered once, by the estimator.
ESTIMATE_FILTER_S = 0.0


@dataclass
class ControllerGains:
    """Gains and limits. kp is dimensionless (fraction of the error corrected at once),
    ki in 1/s; pressures in Pa; filter_s the low-pass on a measured tip pose (truth, motion
    capture; use ESTIMATE_FILTER_S on an estimate); feedback_delay_s how much later than the
    command the measured tip shows it, s (the feedback compares with the reference that old)."""

    kp: float = 0.0
    ki: float = 2.0
    max_pressure_pa: float = 1.2e5
    nominal_pressure_pa: float = 0.3e5
    nominal_weight_m_per_bar: float = 1e-4
    reach_tolerance_m: float = 1e-3
    transition_s: float = 1.5
    filter_s: float = 0.1
    feedback_delay_s: float = 0.15
    law: str = "integral"

    def validate(self) -> None:
        if self.law not in CONTROL_LAWS:
            raise BhaError(f"control law {self.law!r} not allowed: choose one of {', '.join(CONTROL_LAWS)}")
        for name in ("kp", "ki", "nominal_weight_m_per_bar", "reach_tolerance_m", "transition_s", "filter_s",
                     "feedback_delay_s"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise BhaError(f"controller gain {name}: {v} not allowed: must be finite and >= 0")
        if not 0 < self.max_pressure_pa <= HARDWARE_MAX_PRESSURE_PA:
            raise BhaError(f"controller max_pressure_pa: {self.max_pressure_pa} not allowed: "
                           f"must be in (0, {HARDWARE_MAX_PRESSURE_PA:g}] Pa")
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
        self.filtered_tip_m: np.ndarray | None = None
        # Transition from the previous feedforward/reference to the current one.
        self._from_pa = np.zeros(channels)
        self._from_ref_m: np.ndarray | None = None
        self._from_offset_m: np.ndarray | None = None
        self._elapsed_s = 0.0
        self._transition_s = self.gains.transition_s
        # The feedforward along the straight path: pressures of the last period (None: not
        # started) and the model's Jacobian there.
        self._path_pa: np.ndarray | None = None
        self._period_s = 0.02  # the last update's period, s (sizes the path's trust region)
        # Where the model was linearised last on the path: pressures Pa, tip m, Jacobian m/Pa.
        self._path_lin: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.mpc = PredictiveLaw(channels, self.gains.max_pressure_pa, DEFAULT_SLEW_RATE_PA_PER_S, self.gains.ki,
                                 self.gains.feedback_delay_s) if self.gains.law == "mpc" else None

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
                            xtol=1e-6, ftol=1e-6, gtol=1e-8, max_nfev=60)
        u = sol.x * PA_PER_BAR
        tip = self.model.static_tip(u)
        dist = float(np.linalg.norm(tip - target))
        reachable = dist <= g.reach_tolerance_m
        return Feedforward(u, target.copy() if reachable else tip, tip, reachable, dist)

    def set_target(self, target_m: np.ndarray, transition_s: float | None = None,
                   feedforward: Feedforward | None = None, jacobian: np.ndarray | None = None) -> Feedforward:
        """New target: recompute the feedforward and the Jacobian there; keep the integral
        (it holds the learnt model error, which changes little between nearby targets).

        transition_s: length of this move's blend, s (None = the gains' transition_s).
        feedforward: `inverse_statics` of this target already solved by the caller.
        jacobian: (3, n) `model.tip_jacobian` at feedforward's pressures, m/Pa, already
            computed by the caller (with `feedforward`; a solve off the control thread).
        """
        previous = self.ff
        start = previous.pressures_pa if previous is not None else None
        ff = feedforward if feedforward is not None else self.inverse_statics(target_m, start)
        if previous is None:
            # First target: start from the pressures last sent (vented at start-up) and
            # from where the tip is, once it has been measured.
            self._from_pa = self.output_pa.copy()
            self._from_ref_m = None if self.filtered_tip_m is None else self.filtered_tip_m.copy()
        else:
            # From where the previous move is now: its path's pressures and reference.
            blend = self._blend()
            if blend < 1.0 and self._path_pa is not None:
                self._from_pa = self._path_pa.copy()
            else:
                self._from_pa = self._from_pa + blend * (previous.pressures_pa - self._from_pa)
            self._from_ref_m = self._line(blend, previous)
        self._path_pa = None
        self._elapsed_s = 0.0
        self._transition_s = self.gains.transition_s if transition_s is None else float(transition_s)
        self._from_offset_m = None
        self.ff = ff
        self.jacobian = self.model.tip_jacobian(ff.pressures_pa) if jacobian is None else np.asarray(jacobian, float)
        return ff

    def _profile(self) -> tuple[np.ndarray, np.ndarray]:
        """Feedforward pressures and reference tip at this point of the transition (one
        step of the path's feedforward: call once a period)."""
        ff = self.ff
        if ff is None:
            raise RuntimeError("TipController has no target yet")
        s = self._blend()
        if s < 1.0:
            return self._path_step(s, ff, 0.0), self._line(s, ff)
        after_s = self._elapsed_s - self._transition_s
        if self._path_pa is not None and after_s < _PATH_FADE_S:
            return self._path_step(1.0, ff, _min_jerk(after_s / _PATH_FADE_S)), ff.reference_m
        self._path_pa = None
        self._path_lin = None
        return ff.pressures_pa, ff.reference_m

    def _line(self, s: float, ff: Feedforward) -> np.ndarray:
        """The reference at blend `s` of the move to `ff`: on the straight line from where
        the move started (the previous reference, or the measured tip) to ff's reference."""
        start = ff.reference_m if self._from_ref_m is None else self._from_ref_m
        return start + s * (ff.reference_m - start)

    def _path_step(self, s: float, ff: Feedforward, fade: float) -> np.ndarray:
        """The feedforward's next pressures on the straight path (Pa): one bounded
        Gauss-Newton step from the last ones towards the model tip that puts the reference
        on the line, the redundant directions pulled to the blend of the old and the new
        pressures. At the end of the line (s = 1) that step converges on ff's own
        pressures, where the line stays within the model's reach; `fade` (0..1, over
        _PATH_FADE_S after the blend) takes the rest, so the path never ends in a step."""
        g = self.gains
        u, from_offset = self._path_pa, self._from_offset_m
        if u is None or from_offset is None:
            u = self._from_pa.copy()
            # The model's error at the start (a measured first tip, a model that is off)
            # blends out along the move, as the reference's offset from the model's tip.
            from_offset = self._line(0.0, ff) - self.model.static_tip(u)
            self._from_offset_m = from_offset
        offset = (1.0 - s) * from_offset + s * (ff.reference_m - ff.model_tip_m)
        goal = self._line(s, ff) - offset
        jacobian, tip = self.model.tip_jacobian(u), self.model.static_tip(u)
        self._path_lin = (u.copy(), tip, jacobian)
        jac_bar = jacobian * PA_PER_BAR
        blend_pa = self._from_pa + s * (ff.pressures_pa - self._from_pa)
        w = _PATH_PULL_M_PER_BAR
        a = np.vstack([jac_bar, w * np.eye(self.channels)])
        b = np.concatenate([goal - tip, w * (blend_pa - u) / PA_PER_BAR])
        # Trust region: at most _PATH_RATE_FACTOR times the blend's steepest slope a period.
        # Where the line leaves the model's reach (a move from rest that starts downwards,
        # below the shortest bellows) an unlimited step jumped 0.9 bar in a period: a kick
        # that swung the trunk by 100 mm.
        blend_rate_bar = _MIN_JERK_PEAK_SLOPE * np.max(np.abs(ff.pressures_pa - self._from_pa)) / PA_PER_BAR \
            / max(self._transition_s, 1e-9)
        reach_bar = max(_PATH_RATE_FACTOR * blend_rate_bar * self._period_s, _PATH_MIN_STEP_BAR)
        lower = np.maximum(-u / PA_PER_BAR, -reach_bar)
        upper = np.minimum((g.max_pressure_pa - u) / PA_PER_BAR, reach_bar)
        step_bar = lsq_linear(a, b, bounds=(np.minimum(lower, upper - 1e-12), upper), method="bvls").x
        path = np.clip(u + step_bar * PA_PER_BAR, 0.0, g.max_pressure_pa)
        self._path_pa = (1.0 - fade) * path + fade * blend_pa
        return self._path_pa.copy()

    def _reference_at(self, elapsed_s: float, ff: Feedforward) -> np.ndarray:
        """The reference `elapsed_s` after the move to `ff` began, m (clipped to the move)."""
        t = self._transition_s
        return self._line(_min_jerk(elapsed_s / t if t > 0 else 1.0), ff)

    def _blend(self) -> float:
        """How far the current transition is, 0 (old target) to 1 (new one)."""
        return _min_jerk(self._elapsed_s / self._transition_s if self._transition_s > 0 else 1.0)

    def hold(self) -> None:
        """Stop the transition where it is: the blended pressures and reference of this
        instant become the target, so the arm keeps its present shape (the integral stays)."""
        if self.ff is None:
            return
        u, reference = self._profile()
        tip = self.model.static_tip(u)
        self.ff = Feedforward(u, reference, tip, True, float(np.linalg.norm(tip - reference)))
        self._from_pa = u.copy()
        self._from_ref_m = reference.copy()
        self._from_offset_m = None
        self._path_pa = None
        self._transition_s = 0.0

    # --- feedback -----------------------------------------------------------------------
    def reset(self) -> None:
        self.integral_pa[:] = 0.0
        if self.mpc is not None:
            self.mpc.offset_mm = None
            self.mpc.start_from(self.output_pa)

    def update(self, measured_tip_m: np.ndarray, dt_s: float) -> np.ndarray:
        """One control period: returns the pressures to command, Pa, within [0, max]."""
        if self.ff is None:
            raise BhaError("controller has no target yet")
        g = self.gains
        tip = np.asarray(measured_tip_m, float)
        if self.filtered_tip_m is None:
            self.filtered_tip_m = tip.copy()
        else:
            a = 1.0 - np.exp(-dt_s / g.filter_s) if g.filter_s > 0 else 1.0
            self.filtered_tip_m += a * (tip - self.filtered_tip_m)
        if self._from_ref_m is None:
            self._from_ref_m = self.filtered_tip_m.copy()
        self._elapsed_s += dt_s
        self._period_s = dt_s
        u_ff, _ = self._profile()
        if self.mpc is not None:
            return self._predictive_update(u_ff, dt_s)
        error = self._reference_at(self._elapsed_s - g.feedback_delay_s, self.ff) - self.filtered_tip_m
        base = u_ff + self.integral_pa
        # Channels pinned at a limit stay out of the correction if it pushes them further.
        free = np.ones(self.channels, bool)
        for _ in range(self.channels):
            step = _restricted_pinv(self.jacobian, free) @ error
            pinned = ((base <= 0.0) & (step < 0)) | ((base >= g.max_pressure_pa) & (step > 0))
            if not np.any(pinned & free):
                break
            free &= ~pinned
        self.integral_pa = self.integral_pa + g.ki * dt_s * step
        raw = u_ff + g.kp * step + self.integral_pa
        out = np.clip(raw, 0.0, g.max_pressure_pa)
        # Back-calculation: the integral absorbs whatever the limits cut off.
        self.integral_pa += out - raw
        self.saturated = (out <= 0.0) | (out >= g.max_pressure_pa)
        self.output_pa = out
        return out.copy()

    def _predictive_update(self, u_ff: np.ndarray, dt_s: float) -> np.ndarray:
        """The MPC's period: linearised at the path's last point (or the target's solution),
        the reference's coming points as its horizon."""
        ff, mpc, tip = self.ff, self.mpc, self.filtered_tip_m
        if ff is None or mpc is None or tip is None:
            raise RuntimeError("TipController: the MPC needs a target and a measurement")
        u_lin, y_lin, jacobian = self._path_lin or (u_ff, ff.model_tip_m, self.jacobian)
        coming = [self._reference_at(self._elapsed_s + k * dt_s, ff) for k in range(1, mpc.settings.horizon + 1)]
        out = mpc.update(tip * 1e3, np.array(coming) * 1e3, u_lin, y_lin, jacobian, dt_s)
        self.saturated = (out <= 0.0) | (out >= self.gains.max_pressure_pa)
        self.output_pa = out
        return out.copy()


# Weight of the path's pull towards the blended pressures, m of tip error per bar: far below
# the Jacobian's singular values (about 0.05-0.2 m/bar), so it settles only the redundant
# directions (and bounds the step near a singular shape).
_PATH_PULL_M_PER_BAR = 1e-3
# Damping of the feedback's pseudo-inverse, m/bar (see _restricted_pinv).
_FEEDBACK_DAMPING_M_PER_BAR = 0.01
# The path's trust region: a period's step at most this many times the blend's steepest
# slope (minimum jerk: 1.875 x the change / the duration), never below _PATH_MIN_STEP_BAR.
_MIN_JERK_PEAK_SLOPE = 1.875
_PATH_RATE_FACTOR = 2.0
_PATH_MIN_STEP_BAR = 0.002
# Time after the blend over which the path's pressures fade into the target's solution, s
# (a path the model could not follow, at a limit, would otherwise end in a step).
_PATH_FADE_S = 0.2


def _min_jerk(s: float) -> float:
    """0 -> 1 with zero velocity and acceleration at both ends (s clipped to [0, 1])."""
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def _restricted_pinv(jacobian: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Damped pseudo-inverse using only the free columns (zero rows for pinned channels).

    Damped (J'(JJ' + l^2 I)^-1, l = _FEEDBACK_DAMPING_M_PER_BAR): with most channels pinned
    at zero (a move from rest) the free columns can be nearly parallel, and a plain
    pseudo-inverse turned a 2 mm error into a 2.4 bar step of the integral (the trunk
    swung by 160 mm); the damping costs the arm's weakest direction (about 0.05 m/bar)
    4 % of its gain."""
    out = np.zeros((jacobian.shape[1], jacobian.shape[0]))
    if np.any(free):
        j = jacobian[:, free]
        damping = (_FEEDBACK_DAMPING_M_PER_BAR / PA_PER_BAR) ** 2
        out[free] = j.T @ np.linalg.inv(j @ j.T + damping * np.eye(j.shape[0]))
    return out
