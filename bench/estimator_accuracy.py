"""Accuracy of the tip estimator over the workspace; prints JSON (never asserted in tests).

500 random static pressure combinations in 0..1.5 bar (seeded), with and without gravity;
pots quantised (10 bits) and noisy at the simulator's default figures, filtered as the
estimator node filters them (and a single raw reading for comparison); pressures read back
in whole mbar with noise. Median, 95th percentile and maximum tip error per method:
cc, cc+model (the plant's own config), cc+wrong (axial stiffness +20 %, effective area
-20 %, bending and torsion +20 %), cc+lengths (no pressures: the plant's config at the
pressures inferred from the filtered lengths). Goal: median <= 3 mm, p95 <= 8 mm. docs/validation.md
("Tip estimator") quotes these figures.

One entry per length-filter time constant (--filters): 0.1 s is the estimator node's filter
without pressures (cc+lengths), 0.5 s its residual filter with pressures, which
at rest averages the pots exactly as a plain filter of that length (the model term is
constant there), so the "cc+model" figures of the 0.5 s entry are the node's with pressures.

Usage: python bench/estimator_accuracy.py [--samples 500] [--seed 12] [--filters 0.1 0.5]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bha_ros.estimation.accuracy import evaluate  # noqa: E402
from bha_ros.model.build import build_model  # noqa: E402
from bha_ros.model.full.model import FullArmModel  # noqa: E402
from bha_ros.progress import track  # noqa: E402
from bha_ros.sensors.calibration_file import load_pot_calibration  # noqa: E402
from bha_ros.sensors.pressure_readback import PressureReadbackSpec  # noqa: E402
from bha_ros.sensors.string_pots import PotSensorSpec  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=500)
    ap.add_argument("--seed", type=int, default=12)
    ap.add_argument("--filters", type=float, nargs="+", default=[0.1, 0.5],
                    help="estimator length-filter time constants, s")
    args = ap.parse_args()
    params = build_model(ROOT / "config/arm.yaml").params
    cal = load_pot_calibration(ROOT / "config/string_pots.yaml")
    pots, readback = PotSensorSpec(rate_hz=20.0, noise_counts=0.5), PressureReadbackSpec()
    out = {"samples_requested": args.samples, "pressure_range_bar": [0.0, params.max_pressure_pa / 1e5],
           "pot": pots.__dict__, "readback": readback.__dict__,
           "metres_per_count": float(cal.metres_per_count[0]), "goal": {"median_mm": 3.0, "p95_mm": 8.0}}
    runs = [(filter_s, gravity) for filter_s in args.filters for gravity in (True, False)]
    for filter_s, gravity in track(runs, len(runs), "estimator_accuracy: filters x gravity", "run"):
        entry = out.setdefault("filter_s", {}).setdefault(f"{filter_s:g}", {})
        t0 = time.perf_counter()
        plant = FullArmModel(params, gravity=gravity)
        summary = evaluate(plant, cal, pots, readback, filter_s, args.samples, args.seed, gravity).summary()
        summary["wall_s"] = round(time.perf_counter() - t0, 1)
        entry["gravity" if gravity else "no_gravity"] = summary
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
