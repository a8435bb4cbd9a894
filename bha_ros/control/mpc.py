"""Model-predictive tip control (`control_law: mpc`): a short-horizon QP over the pressures.

Each control period, around the feedforward's point (pressures u_lin, the model's tip y_lin
there and its Jacobian J, from the controller's own model):

- prediction: the valves' first-order lag (time constant tau) from the pressures this law
  has commanded, p_k+1 = a p_k + (1 - a) u_k with a = exp(-dt / tau); the tip quasi-static
  on them, y_k = y_lin + J (p_k - u_lin) + d;
- d, the offset between the model and the measured tip, estimated by a first-order observer
  on the measurement against the prediction of the pressures it shows: the measurement is
  `feedback_delay_s` old, so it is compared with the pressures of that long ago (gain
  1 - exp(-ki dt): the integral law's bandwidth), which makes the law offset-free;
- cost over `horizon` periods: |y_k - r_k|^2 (mm) against the reference's coming points
  (the straight path ahead: the law sees the move coming), plus move_weight |u_j - u_j-1|^2
  (bar) and posture_weight |N (u_j - u_lin)|^2 on the Jacobian's null space N (the redundant
  inputs stay at the feedforward's, without biasing the tip);
- constraints: 0 <= u_j <= max pressure, |u_j - u_j-1| <= the gateway's slew limit over
  one period (the rate limit);
- decision: three blocks of moves (the first period, the next two, the rest of the
  horizon), 18 variables, solved by bha_ros.control.qp (dense ADMM, warm-started); the first
  block is sent.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from bha_ros.control.qp import solve_qp
from bha_ros.errors import BhaError
from bha_ros.units import PA_PER_BAR

MM_PER_M = 1e3
# ADMM step, tolerance (bar) and iteration cap for these problems (mm and bar, tip error
# weights about 1e3-1e4 per bar^2): measured on the arm's Jacobian, about 12 iterations to
# within 3e-5 bar of the optimum (rho 1: 9 but 2e-4 bar off; 1e4: 180 iterations).
_ADMM_RHO = 10.0
_ADMM_TOLERANCE_BAR = 1e-4
_ADMM_MAX_ITERATIONS = 100


@dataclass(frozen=True)
class MpcSettings:
    """horizon in control periods; block_starts: the period each move block begins at;
    weights relative to 1 per mm^2 of tip error; tau_s the valves' time constant, s."""

    horizon: int = 12
    block_starts: tuple[int, ...] = (0, 1, 3)
    move_weight_per_bar2: float = 300.0
    posture_weight_per_bar2: float = 1.0
    valve_time_constant_s: float = 0.05

    def validate(self) -> None:
        if self.horizon < 1 or list(self.block_starts) != sorted(set(self.block_starts)) \
                or self.block_starts[0] != 0 or self.block_starts[-1] >= self.horizon:
            raise BhaError(f"MPC horizon {self.horizon} / block_starts {self.block_starts} not allowed: blocks "
                           "must start at 0, rise, and begin within the horizon")
        for name in ("move_weight_per_bar2", "posture_weight_per_bar2", "valve_time_constant_s"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise BhaError(f"MPC {name}: {v} not allowed: must be finite and >= 0")


class PredictiveLaw:
    """The MPC's state (modelled valve pressures, their recent history, the offset d) and
    one solve a period; see the module docstring."""

    def __init__(self, channels: int, max_pressure_pa: float, slew_pa_per_s: float, ki_per_s: float,
                 feedback_delay_s: float, settings: MpcSettings | None = None) -> None:
        self.settings = s = settings or MpcSettings()
        s.validate()
        self.channels = channels
        self.max_bar = max_pressure_pa / PA_PER_BAR
        self.slew_bar_per_s = slew_pa_per_s / PA_PER_BAR
        self.ki_per_s = ki_per_s
        self.feedback_delay_s = feedback_delay_s
        self.pressure_bar = np.zeros(channels)  # the valves as this law predicts them
        self._history: deque[np.ndarray] = deque()
        self.offset_mm: np.ndarray | None = None
        self.command_bar = np.zeros(channels)
        self._x: np.ndarray | None = None
        self.iterations = 0

    def start_from(self, pressures_pa: np.ndarray) -> None:
        """The valves are at these pressures now (a controller that took over)."""
        self.pressure_bar = np.asarray(pressures_pa, float) / PA_PER_BAR
        self.command_bar = self.pressure_bar.copy()
        self._history.clear()
        self._x = None

    def update(self, measured_mm: np.ndarray, reference_mm: np.ndarray, u_lin_pa: np.ndarray,
               y_lin_m: np.ndarray, jacobian_m_per_pa: np.ndarray, dt_s: float) -> np.ndarray:
        """One period: the pressures to command, Pa. reference_mm (horizon, 3): the
        reference at the next `horizon` periods; the linearisation: u_lin (Pa), the model's
        tip there (m) and its Jacobian (m/Pa)."""
        s = self.settings
        n, c = s.horizon, self.channels
        jac = jacobian_m_per_pa * PA_PER_BAR * MM_PER_M  # mm/bar
        u_lin = u_lin_pa / PA_PER_BAR
        y_lin = y_lin_m * MM_PER_M
        # The offset, from the measurement and the pressures it shows (feedback_delay_s old).
        lag = int(round(self.feedback_delay_s / dt_s))
        seen = self.pressure_bar if lag == 0 or len(self._history) < lag else self._history[-lag]
        predicted = y_lin + jac @ (seen - u_lin)
        if self.offset_mm is None:
            self.offset_mm = measured_mm - predicted
        else:
            self.offset_mm += (1.0 - np.exp(-self.ki_per_s * dt_s)) * (measured_mm - predicted - self.offset_mm)
        # Prediction p_k = a^k p0 + sum_j c_kj u_j over the horizon's periods k = 1..n.
        a = np.exp(-dt_s / s.valve_time_constant_s) if s.valve_time_constant_s > 0 else 0.0
        blocks = len(s.block_starts)
        block_of = np.searchsorted(np.asarray(s.block_starts), np.arange(n), side="right") - 1
        coeff = np.zeros((n, blocks))
        free = np.zeros(n)
        for k in range(1, n + 1):
            free[k - 1] = a**k
            for i in range(k):
                coeff[k - 1, block_of[i]] += a ** (k - 1 - i) * (1.0 - a)
        nv = blocks * c
        p_mat = np.zeros((nv, nv))
        q_vec = np.zeros(nv)
        for k in range(n):
            g = np.kron(coeff[k], jac)  # (3, nv)
            h = jac @ (free[k] * self.pressure_bar - u_lin) + y_lin + self.offset_mm - reference_mm[k]
            p_mat += g.T @ g
            q_vec += g.T @ h
        # Moves: u_0 - u_prev, u_j - u_j-1.
        diff = np.eye(nv) - np.eye(nv, k=-c)
        w = s.move_weight_per_bar2
        p_mat += w * diff.T @ diff
        q_vec[:c] -= w * self.command_bar
        # Posture: the null space of the Jacobian at the feedforward's pressures.
        null = np.eye(c) - np.linalg.pinv(jac) @ jac
        nn = s.posture_weight_per_bar2 * null.T @ null
        for j in range(blocks):
            sl = slice(j * c, (j + 1) * c)
            p_mat[sl, sl] += nn
            q_vec[sl] -= nn @ u_lin
        # Constraints: pressures within 0..max; each change of block within the slew limit of
        # one period (the gateway spreads a larger one over the next periods).
        rate = np.full(nv, self.slew_bar_per_s * dt_s)
        move_lower, move_upper = -rate.copy(), rate.copy()
        move_lower[:c] += self.command_bar
        move_upper[:c] += self.command_bar
        a_mat = np.vstack([np.eye(nv), diff])
        lower = np.r_[np.zeros(nv), move_lower]
        upper = np.r_[np.full(nv, self.max_bar), move_upper]
        x0 = self._x if self._x is not None else np.tile(self.command_bar, blocks)
        result = solve_qp(0.5 * (p_mat + p_mat.T), q_vec, a_mat, lower, upper, x0, rho=_ADMM_RHO,
                          tolerance=_ADMM_TOLERANCE_BAR, max_iterations=_ADMM_MAX_ITERATIONS)
        self._x = result.x
        self.iterations = result.iterations
        step = float(self.slew_bar_per_s * dt_s)
        u = np.clip(result.x[:c], np.maximum(0.0, self.command_bar - step),
                    np.minimum(self.max_bar, self.command_bar + step))
        self.command_bar = u
        # The valves one period on; the history keeps the last `lag` periods' pressures.
        self._history.append(self.pressure_bar.copy())
        self.pressure_bar = a * self.pressure_bar + (1.0 - a) * u
        while len(self._history) > max(lag, 1):
            self._history.popleft()
        return u * PA_PER_BAR
