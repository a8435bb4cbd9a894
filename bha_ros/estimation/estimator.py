"""Shape and tip pose of the arm from measured bellows lengths, with a covariance.

Method (docs/validation.md, "Tip estimator"): constant curvature from the three lengths of
each section, optionally corrected by the full model's deviation from constant curvature at
the measured pressures (bha_ros.estimation.model_correction). The covariance propagates the
length noise through the kinematics (central differences, 6 lengths -> 6 pose coordinates)
and adds a floor for what the method itself misses (`method_error_m`, `method_error_rad`,
set from the measured accuracy of the method in use).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bha_ros.estimation.constant_curvature import plate_frames, section_arcs
from bha_ros.estimation.model_correction import PlateCorrection
from bha_ros.model.full.kinematics import Arc
from bha_ros.model.full.rotations import log_so3, matrix_to_quaternion

# Central-difference step of the covariance Jacobian, m (far below a pot count of 1.6 mm,
# far above rounding).
_FD_STEP_M = 1e-5


@dataclass(frozen=True)
class ShapeEstimate:
    """One estimate.

    Attributes:
        arcs: the constant-curvature arc of each section (in its base plate's frame).
        plate_poses: (2, 7) x, y, z (m), qx, qy, qz, qw of each section's end plate, base frame.
        tip_covariance: (6, 6) of the tip pose: x, y, z (m^2) then rotation about x, y, z
            (rad^2, small angles in the base frame), the order of PoseWithCovariance.
        corrected: whether the model correction was applied.
    """

    arcs: list[Arc]
    plate_poses: np.ndarray
    tip_covariance: np.ndarray
    corrected: bool


@dataclass(frozen=True)
class EstimatorConfig:
    """offsets_m: bellows offset per section (m); length_std_m: standard deviation of each
    measured length (m, (6,)) after filtering; method_error_m / method_error_rad: standard
    deviation floor of the method's own error per axis."""

    offsets_m: tuple[float, float]
    length_std_m: np.ndarray
    method_error_m: float
    method_error_rad: float


def _frames(lengths_m: np.ndarray, offsets_m, correction: PlateCorrection | None):
    arcs = section_arcs(lengths_m, offsets_m)
    frames = plate_frames(arcs)
    if correction is not None:
        frames = [(p + correction.offsets_m[k], correction.rotations[k] @ r) for k, (p, r) in enumerate(frames)]
    return arcs, frames


def estimate(lengths_m: np.ndarray, config: EstimatorConfig,
             correction: PlateCorrection | None = None) -> ShapeEstimate:
    """Estimate from six bellows lengths (m, order s1_b1..s2_b3)."""
    lengths = np.asarray(lengths_m, float)
    if lengths.shape != (6,) or not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
        raise ValueError(f"bellows lengths must be 6 finite positive values in m, got {lengths_m!r}")
    arcs, frames = _frames(lengths, config.offsets_m, correction)
    tip_p, tip_r = frames[-1]
    jac = np.empty((6, 6))
    for j in range(6):
        d = np.zeros(6)
        d[j] = _FD_STEP_M
        _, plus = _frames(lengths + d, config.offsets_m, correction)
        _, minus = _frames(lengths - d, config.offsets_m, correction)
        jac[:3, j] = (plus[-1][0] - minus[-1][0]) / (2 * _FD_STEP_M)
        jac[3:, j] = log_so3(plus[-1][1] @ minus[-1][1].T) / (2 * _FD_STEP_M)
    cov = jac @ np.diag(np.asarray(config.length_std_m, float) ** 2) @ jac.T
    cov += np.diag([config.method_error_m**2] * 3 + [config.method_error_rad**2] * 3)
    poses = np.array([np.concatenate([p, matrix_to_quaternion(r)]) for p, r in frames])
    return ShapeEstimate(arcs, poses, cov, correction is not None)


class LengthFilter:
    """First-order low-pass on the measured lengths (time constant `time_constant_s`, s;
    0 passes readings through). Averages pot noise and quantisation (the noise dithers the
    counts) at the price of lag."""

    def __init__(self, time_constant_s: float) -> None:
        if not (np.isfinite(time_constant_s) and time_constant_s >= 0):
            raise ValueError(f"time_constant_s must be finite and >= 0, got {time_constant_s}")
        self.time_constant_s = float(time_constant_s)
        self.value: np.ndarray | None = None
        self._time_s: float | None = None

    def reset(self) -> None:
        self.value, self._time_s = None, None

    def update(self, time_s: float, lengths_m: np.ndarray) -> np.ndarray:
        x = np.asarray(lengths_m, float)
        if self.value is None or self.time_constant_s == 0 or self._time_s is None or time_s < self._time_s:
            # First reading, no filtering, or a clock that went back (a reset): start over.
            self.value = x.copy()
        else:
            a = 1.0 - np.exp(-(time_s - self._time_s) / self.time_constant_s)
            self.value = self.value + a * (x - self.value)
        self._time_s = time_s
        return self.value.copy()

    def std_factor(self, sample_period_s: float) -> float:
        """Noise standard deviation after the filter over before, for white noise sampled
        every `sample_period_s` (steady state)."""
        if self.time_constant_s == 0:
            return 1.0
        a = 1.0 - np.exp(-sample_period_s / self.time_constant_s)
        return float(np.sqrt(a / (2.0 - a)))


class PressureAidedFilter:
    """Length filter that uses the model's lengths at the measured pressures to avoid lag.

    Without model lengths it is a `LengthFilter` (`plain_s`). With them (the correction's
    static solve at the latest measured pressures), only the residual measured - model is
    low-passed, with the longer `residual_s`, and the model's lengths are added back:
        L = L_model(p) + lowpass(L_measured - L_model(p)).
    What the pressures explain passes at once (no filter lag in a control loop); the pots'
    noise and quantisation and the model's own error are averaged over `residual_s`. At
    rest both give the same average (the model term is constant there).
    """

    def __init__(self, plain_s: float, residual_s: float) -> None:
        self.plain = LengthFilter(plain_s)
        self.residual = LengthFilter(residual_s)
        self.aided = False

    def reset(self) -> None:
        self.plain.reset()
        self.residual.reset()

    def update(self, time_s: float, lengths_m: np.ndarray, model_lengths_m: np.ndarray | None) -> np.ndarray:
        plain = self.plain.update(time_s, lengths_m)
        if model_lengths_m is None:
            if self.aided:
                self.residual.reset()
            self.aided = False
            return plain
        model = np.asarray(model_lengths_m, float)
        if not self.aided:
            # Start the residual from the plain filter's state, not from one noisy reading.
            self.residual.reset()
            self.residual.update(time_s, plain - model)
            self.aided = True
            return plain
        return model + self.residual.update(time_s, np.asarray(lengths_m, float) - model)

    def std_factor(self, sample_period_s: float) -> float:
        active = self.residual if self.aided else self.plain
        return active.std_factor(sample_period_s)
