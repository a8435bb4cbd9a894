"""How much loop latency the tip loop on the estimate takes; prints JSON (never asserted in tests).

The in-process loop of bha_ros.control.sampled_loop (full model with gravity, valves,
slew limiter, pots and pressure read-back at 20 Hz, the estimator's code, the controller
with its model wrong: axial stiffness +20 %, area -20 %, bending and torsion +20 %), ten
seeded targets (seed 2026, as test_closed_loop_estimate.py), 3 s each; the true tip error
at the end of each hold, per extra latency between the pots and the controller (the
computing time of a loaded machine) and per gain set. docs/validation.md ("Delays in the
loop") quotes these figures.

Usage: python bench/control_latency.py [--latencies 0 0.05 0.1 0.15 0.2 0.3]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bha_ros.control.sampled_loop import LoopTiming, SampledLoop  # noqa: E402
from bha_ros.control.tip_controller import ESTIMATE_FILTER_S, ControllerGains  # noqa: E402
from bha_ros.estimation.accuracy import wrong_model  # noqa: E402
from bha_ros.model.build import build_model  # noqa: E402
from bha_ros.model.full.model import FullArmModel  # noqa: E402
from bha_ros.progress import track  # noqa: E402
from bha_ros.sensors.calibration_file import load_pot_calibration  # noqa: E402

GAIN_SETS = {
    "default (ki 2, no filter on the estimate)": ControllerGains(filter_s=ESTIMATE_FILTER_S),
    "ki 2.5, 0.1 s filter on the estimate (for comparison)": ControllerGains(ki=2.5, filter_s=0.1),
}


def errors_mm(latency_s: float, gains: ControllerGains, targets: list[np.ndarray]) -> list[float]:
    params = build_model(ROOT / "config/arm.yaml").params
    loop = SampledLoop(FullArmModel(params), FullArmModel(params), wrong_model(params, gravity=True),
                       load_pot_calibration(ROOT / "config/string_pots.yaml"),
                       replace(LoopTiming(), estimate_latency_s=latency_s), replace(gains))
    loop.run(0.2)
    out = []
    for target in targets:
        loop.set_target(target)
        loop.run(3.0)
        out.append(round(float(np.linalg.norm(loop.true_tip_m() - target)) * 1e3, 2))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--latencies", type=float, nargs="+", default=[0.0, 0.05, 0.1, 0.15, 0.2, 0.3],
                    help="extra latency between the pots and the controller, s")
    args = ap.parse_args()
    plant = build_model(ROOT / "config/arm.yaml")
    rng = np.random.default_rng(2026)
    targets = [plant.static(rng.uniform(0.0, 1.0e5, 6)).tip_position_m.copy() for _ in range(10)]
    out: dict = {"targets": 10, "hold_s": 3.0, "bound_mm": 5.0, "gains": {}}
    runs = [(name, gains, latency) for name, gains in GAIN_SETS.items() for latency in args.latencies]
    for name, gains, latency in track(runs, len(runs), "control_latency: gains x latencies", "run"):
        t0 = time.perf_counter()
        e = errors_mm(latency, gains, targets)
        out["gains"].setdefault(name, {})[f"{latency:g}"] = {
            "max_mm": max(e), "median_mm": round(float(np.median(e)), 2), "errors_mm": e,
            "wall_s": round(time.perf_counter() - t0, 1)}
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
