"""Settled error, overshoot, time to 2 mm and path of the tip loop: seeded runs per backend,
control law and model error, on the pure closed-loop chain; prints JSON (never asserted in tests).

The chain is bha_ros.control.sampled_loop (gateway slew limiter, valves, the full model with
gravity as the plant, pots and pressure read-back, the estimator's code, the controller), on
simulated time, without ROS. Backend "sim" is the chain as it is; backend "can" adds the
virtual arm's CAN path as measured from a CAN demo's bag (sampled_loop.CAN_PATH: command
latency and jitter, the read-back's extra age and the poll's irregular instants). A run
(one seed: targets, sensor noise and transport jitter) starts at rest and steps through
`--targets` targets (the plant's own tips at pressures drawn in 0..1 bar, so reachable),
holding each `--hold` s; per target: the true tip's error at the end of the hold, the time
after which it stays within 2 mm, the overshoot past the target (% of the step) and the
largest distance from the straight line start -> target (bha_ros.analysis.step_response,
as `bha plot` on a bag). Per run the worst of its targets; per configuration the worst run
and how many runs meet the goal (settled <= 2 mm, overshoot <= 5 %, off the line <= 5 mm).

Variants: `nominal` (the controller's and the estimator's model = the plant's config),
`stiffness+20` / `stiffness-20` (their axial, bending and torsional stiffness scaled),
`area+20` / `area-20` (their effective area scaled) and `latency+0.1` (0.1 s more between
the pots and the controller); the plant never changes. Computing time: the controller's
CPU time per 50 Hz period (mean, 99th percentile, max; the period is 20 ms).

Usage: python bench/control_benchmark.py [--seeds 20] [--backends sim can] [--laws integral mpc]
       [--variants nominal ...] [--targets 3] [--hold 3]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bha_ros.analysis.step_response import step_metrics  # noqa: E402
from bha_ros.control.laws import CONTROL_LAWS  # noqa: E402
from bha_ros.control.sampled_loop import CAN_PATH, LoopTiming, SampledLoop  # noqa: E402
from bha_ros.control.tip_controller import ESTIMATE_FILTER_S, ControllerGains  # noqa: E402
from bha_ros.model.build import build_model  # noqa: E402
from bha_ros.model.full.model import FullArmModel  # noqa: E402
from bha_ros.progress import track  # noqa: E402
from bha_ros.sensed_arm import ArmChain  # noqa: E402
from bha_ros.sensors.calibration_file import load_pot_calibration  # noqa: E402

GOAL = {"settled_error_mm": 2.0, "overshoot_percent": 5.0, "path_deviation_mm": 5.0}
STIFFNESS = ("axial_stiffness", "bending_stiffness", "torsional_stiffness")
VARIANTS = {
    "nominal": ({}, 0.0),
    "stiffness+20": ({k: 1.2 for k in STIFFNESS}, 0.0),
    "stiffness-20": ({k: 0.8 for k in STIFFNESS}, 0.0),
    "area+20": ({"effective_area": 1.2}, 0.0),
    "area-20": ({"effective_area": 0.8}, 0.0),
    "latency+0.1": ({}, 0.1),
}


def run_once(seed: int, backend: str, law: str, variant: str, targets: int, hold_s: float) -> dict:
    """One seeded run: the worst of its targets' figures."""
    factors, latency_s = VARIANTS[variant]
    params = build_model(ROOT / "config/arm.yaml").params
    models = params.scaled(**factors) if factors else params
    timing = LoopTiming(estimate_latency_s=latency_s, chain=ArmChain(**CAN_PATH) if backend == "can" else ArmChain())
    loop = SampledLoop(FullArmModel(params), FullArmModel(models), FullArmModel(models),
                       load_pot_calibration(ROOT / "config/string_pots.yaml"), timing,
                       ControllerGains(filter_s=ESTIMATE_FILTER_S, law=law), seed=seed)
    loop.run(0.2)
    rng = np.random.default_rng(seed)
    plant = FullArmModel(params)
    goals = [plant.static(rng.uniform(0.0, 1.0e5, 6)).tip_position_m.copy() for _ in range(targets)]
    starts = []
    for target in goals:
        starts.append(loop.time_s)
        loop.set_target(target)
        loop.run(hold_s)
    t = np.asarray(loop.trace.time_s)
    tip = np.asarray(loop.trace.true_tip_m)
    rows = []
    for start, target in zip(starts, goals):
        m = step_metrics(t, tip, target, start, start + hold_s - 1e-6)
        rows.append({"step_mm": m.step_m * 1e3, "settled_error_mm": m.settled_error_m * 1e3,
                     "overshoot_percent": 100.0 * m.overshoot_m / m.step_m,
                     "time_to_2mm_s": m.time_to_tolerance_s, "path_deviation_mm": m.path_deviation_m * 1e3})
    cpu_ms = np.asarray(loop.trace.update_cpu_s) * 1e3
    settle = [r["time_to_2mm_s"] for r in rows]
    return {"seed": seed,
            "settled_error_mm": round(max(r["settled_error_mm"] for r in rows), 2),
            "overshoot_percent": round(max(r["overshoot_percent"] for r in rows), 2),
            "time_to_2mm_s": None if None in settle else round(max(s for s in settle if s is not None), 2),
            "path_deviation_mm": round(max(r["path_deviation_mm"] for r in rows), 2),
            "cpu_ms": cpu_ms}


def summarise(runs: list[dict]) -> dict:
    cpu_ms = np.concatenate([r.pop("cpu_ms") for r in runs])
    meets = [all(r[k] <= bound for k, bound in GOAL.items()) for r in runs]
    settle = [r["time_to_2mm_s"] for r in runs]
    return {"runs_meeting_goal": f"{sum(meets)}/{len(runs)}",
            "worst": {k: max(r[k] for r in runs) for k in GOAL},
            "worst_time_to_2mm_s": None if None in settle else max(s for s in settle if s is not None),
            "controller_cpu_ms_per_period": {"mean": round(float(cpu_ms.mean()), 2),
                                             "p99": round(float(np.percentile(cpu_ms, 99)), 2),
                                             "max": round(float(cpu_ms.max()), 2)},
            "runs": runs}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=20, help="runs per configuration (seeds 0..N-1)")
    ap.add_argument("--backends", nargs="+", choices=("sim", "can"), default=["sim", "can"])
    ap.add_argument("--laws", nargs="+", choices=CONTROL_LAWS, default=list(CONTROL_LAWS))
    ap.add_argument("--variants", nargs="+", choices=tuple(VARIANTS), default=["nominal"])
    ap.add_argument("--targets", type=int, default=3, help="targets per run")
    ap.add_argument("--hold", type=float, default=3.0, help="hold per target, s")
    args = ap.parse_args()
    configs = [(v, b, law) for v in args.variants for b in args.backends for law in args.laws]
    out: dict = {"goal": GOAL, "seeds": args.seeds, "targets_per_run": args.targets, "hold_s": args.hold,
                 "results": {}}
    for variant, backend, law in configs:
        t0 = time.perf_counter()
        runs = [run_once(seed, backend, law, variant, args.targets, args.hold)
                for seed in track(range(args.seeds), args.seeds, f"{variant} {backend} {law}", "run")]
        entry = summarise(runs)
        entry["wall_s"] = round(time.perf_counter() - t0, 1)
        print(f"{variant} {backend} {law}: {entry['runs_meeting_goal']} meet the goal, worst {entry['worst']}, "
              f"cpu {entry['controller_cpu_ms_per_period']} ms", file=sys.stderr, flush=True)
        out["results"].setdefault(variant, {}).setdefault(backend, {})[law] = entry
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
