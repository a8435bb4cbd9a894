"""The full model's deviation from constant curvature, as a correction to an arc estimate.

Under gravity a section's bending moment varies along it, so the arm is not exactly two
arcs: the constant-curvature (CC) pose computed from the bellows lengths misses the real
plate poses by a few millimetres. The full model predicts that miss. At the measured
pressures p it solves the equilibrium, then compares its plate poses with the CC poses
computed from its own bellows lengths:
    dx_k = x_model,k(p) - x_cc,k(L_model(p)),   dR_k = R_model,k(p) R_cc,k(L_model(p))^T
and the estimate from the measured lengths L becomes x = x_cc,k(L) + dx_k, R = dR_k R_cc,k(L).
The miss depends on the shape and the loads, hardly on the stiffnesses (which scale the
shape, not its departure from an arc), so a model that is somewhat wrong still corrects well
(docs/validation.md, "Tip estimator", measures both).

Without measured pressures (`from_lengths`) the pressures are inferred: those whose
equilibrium has the measured bellows lengths (bounded least squares on the six lengths,
finite-difference Jacobian), and the correction is taken there. It needs only what the pots
give; the model's stiffnesses then enter through the inferred pressures as well.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from bha_ros.estimation.constant_curvature import plate_frames, section_arcs
from bha_ros.model.full.model import FullArmModel
from bha_ros.model.full.rotations import quaternion_to_matrix


@dataclass(frozen=True)
class PlateCorrection:
    """Per section end plate: position offset (m, base frame) and rotation offset (3, 3);
    and the model's bellows lengths (m) at the pressures it was computed at."""

    offsets_m: np.ndarray       # (2, 3)
    rotations: np.ndarray       # (2, 3, 3)
    pressures_pa: np.ndarray    # (6,) the pressures it was computed at
    lengths_m: np.ndarray       # (6,) the model's bellows lengths there


class ModelCorrection:
    """Computes `PlateCorrection`s with a full model (warm-started static solves).

    Args:
        model: the estimator's full model (its own config; it need not be the plant's).
        offsets_m: bellows offsets per section used by the CC kinematics, m.
    """

    def __init__(self, model: FullArmModel, offsets_m: tuple[float, float]) -> None:
        self.model = model
        self.offsets_m = offsets_m

    def at(self, pressures_pa: np.ndarray) -> PlateCorrection:
        """The correction at these pressures (Pa, (6,), within the model's range).

        Raises:
            BhaError: a pressure is out of the model's range; ConvergenceError: no equilibrium.
        """
        p = np.asarray(pressures_pa, float)
        snap = self.model.static(p)
        cc = plate_frames(section_arcs(snap.bellows_lengths_m, self.offsets_m))
        offsets = np.array([snap.plate_poses[k, :3] - cc[k][0] for k in range(2)])
        rotations = np.array([quaternion_to_matrix(snap.plate_poses[k, 3:]) @ cc[k][1].T for k in range(2)])
        return PlateCorrection(offsets, rotations, p.copy(), snap.bellows_lengths_m.copy())

    def pressures_for(self, lengths_m: np.ndarray, start_pa: np.ndarray | None = None) -> np.ndarray:
        """Pressures (Pa, (6,), within the model's range) whose equilibrium has bellows
        lengths closest to `lengths_m` (m, (6,)); warm-started from `start_pa`."""
        target = np.asarray(lengths_m, float)
        p_max = float(self.model.params.max_pressure_pa)
        x0 = np.full(6, 0.3) if start_pa is None else np.clip(np.asarray(start_pa, float) / p_max, 0.0, 1.0)

        def residual(x):  # lengths in mm, pressures scaled to the range: both of order 1
            return (self.model.static(x * p_max).bellows_lengths_m - target) * 1e3

        def jac(x):
            base = residual(x)
            out = np.empty((6, 6))
            for j in range(6):
                step = _FD_STEP if x[j] + _FD_STEP <= 1.0 else -_FD_STEP
                d = x.copy()
                d[j] += step
                out[:, j] = (residual(d) - base) / step
            return out

        sol = least_squares(residual, x0, jac=jac, bounds=(0.0, 1.0), method="trf", xtol=1e-4, ftol=1e-4,
                            max_nfev=8)
        return sol.x * p_max

    def from_lengths(self, lengths_m: np.ndarray, start_pa: np.ndarray | None = None) -> PlateCorrection:
        """The correction at the pressures that explain these lengths (no measured pressures).

        Raises:
            ConvergenceError: no equilibrium on the way.
        """
        return self.at(self.pressures_for(lengths_m, start_pa))


# Finite-difference step of `pressures_for`, as a fraction of the pressure range (1.5 mbar
# at 1.5 bar: far above the static solver's tolerance, far below a bend's scale).
_FD_STEP = 1e-3
