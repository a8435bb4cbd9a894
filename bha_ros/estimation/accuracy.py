"""Accuracy of the tip estimator against the full model over random static pressures.

Each sample: pressures uniform in [0, max]^6; the plant (full model) solved statically from
rest; its bellows lengths read by the pot model (quantised, noisy) at the pot rate for
`settle_s` and filtered as the estimator node filters them (or one raw reading); its
pressures read back as the terminal reports them; then every method estimates the tip:
  cc            constant curvature from the lengths only
  cc+model      plus the correction of the estimator's model (the plant's own config)
  cc+wrong      plus the correction of a deliberately wrong model (axial stiffness +20 %,
                effective area -20 %, bending stiffness +20 %)
  cc+lengths    no pressures: the estimator's model's correction at the pressures that
                explain the filtered lengths (ModelCorrection.from_lengths); filtered only
Errors are Euclidean tip-position distances, m. Used by bench/estimator_accuracy.py (the
figures of docs/validation.md) and, on a few samples, by the tests.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bha_ros.estimation.estimator import EstimatorConfig, LengthFilter, estimate
from bha_ros.estimation.model_correction import ModelCorrection, PlateCorrection
from bha_ros.model.full.model import FullArmModel
from bha_ros.model.full.newton import ConvergenceError
from bha_ros.sensors.pressure_readback import PressureReadback, PressureReadbackSpec
from bha_ros.sensors.string_pots import PotCalibration, PotSensorSpec, StringPots

METHODS = ("cc", "cc+model", "cc+wrong", "cc+lengths")
WRONG_MODEL_FACTORS = {"axial_stiffness": 1.2, "effective_area": 0.8, "bending_stiffness": 1.2,
                       "torsional_stiffness": 1.2}  # Young's modulus +20 % scales both


@dataclass
class AccuracyResult:
    """Tip errors per method (m), of the filtered and of single raw readings; samples
    skipped because the plant had no (stable) equilibrium."""

    filtered_m: dict[str, list[float]] = field(default_factory=lambda: {m: [] for m in METHODS})
    single_m: dict[str, list[float]] = field(default_factory=lambda: {m: [] for m in METHODS})
    skipped: int = 0

    def summary(self) -> dict:
        def stats(errors: list[float]) -> dict:
            e = np.asarray(errors) * 1e3
            return {"median_mm": round(float(np.median(e)), 3), "p95_mm": round(float(np.percentile(e, 95)), 3),
                    "max_mm": round(float(e.max()), 3)} if e.size else {}
        return {"samples": len(self.filtered_m["cc"]), "skipped": self.skipped,
                "filtered": {m: stats(v) for m, v in self.filtered_m.items()},
                "single_reading": {m: stats(v) for m, v in self.single_m.items()}}


def wrong_model(params, gravity: bool) -> FullArmModel:
    return FullArmModel(params.scaled(**WRONG_MODEL_FACTORS), gravity=gravity)


def evaluate(plant: FullArmModel, calibration: PotCalibration, pot_spec: PotSensorSpec,
             readback_spec: PressureReadbackSpec, filter_s: float, samples: int, seed: int,
             gravity: bool, settle_s: float | None = None) -> AccuracyResult:
    """Run `samples` random static cases (see the module docstring)."""
    params = plant.params
    offsets = (float(params.bellows_offset_m[0]), float(params.bellows_offset_m[1]))
    corrections = {"cc+model": ModelCorrection(FullArmModel(params, gravity=gravity), offsets),
                   "cc+wrong": ModelCorrection(wrong_model(params, gravity), offsets)}
    from_lengths = ModelCorrection(FullArmModel(params, gravity=gravity), offsets)
    rng = np.random.default_rng(seed)
    pots = StringPots(calibration, pot_spec, seed=seed + 1)
    readback = PressureReadback(readback_spec, seed=seed + 2)
    lf = LengthFilter(filter_s)
    std = np.sqrt(pot_spec.noise_counts**2 + 1.0 / 12.0) * calibration.metres_per_count
    config = EstimatorConfig(offsets, std * lf.std_factor(1.0 / pot_spec.rate_hz), 0.0, 0.0)
    settle = 5.0 * filter_s if settle_s is None else settle_s
    readings = max(1, int(round(settle * pot_spec.rate_hz)))
    result = AccuracyResult()
    zero = np.zeros(6)
    for _ in range(samples):
        p = rng.uniform(0.0, params.max_pressure_pa, 6)
        try:
            plant.static(zero)
            snap = plant.static(p)
        except ConvergenceError:
            result.skipped += 1
            continue
        if not snap.extra.get("stable", True):
            result.skipped += 1
            continue
        truth = snap.tip_position_m
        raw = [calibration.lengths_m(pots.read(snap.bellows_lengths_m)) for _ in range(readings)]
        lf.reset()
        for i, lengths in enumerate(raw):
            filtered = lf.update(i / pot_spec.rate_hz, lengths)
        measured_p = np.clip(readback.quantise(p), 0.0, params.max_pressure_pa)
        per_method: dict[str, PlateCorrection | None] = {"cc": None}
        for name, corr in corrections.items():
            try:
                corr.model.static(zero)
                per_method[name] = corr.at(measured_p)
            except ConvergenceError:
                per_method[name] = None
        try:
            per_method["cc+lengths"] = from_lengths.from_lengths(filtered, start_pa=None)
        except ConvergenceError:
            per_method["cc+lengths"] = None
        for name in METHODS:
            c = per_method[name]
            if name != "cc" and c is None:
                continue  # counted as missing: that method had no equilibrium here
            pairs = [(filtered, result.filtered_m)] + ([] if name == "cc+lengths" else [(raw[-1], result.single_m)])
            for lengths, out in pairs:
                tip = estimate(lengths, config, c).plate_poses[-1, :3]
                out[name].append(float(np.linalg.norm(tip - truth)))
    return result
