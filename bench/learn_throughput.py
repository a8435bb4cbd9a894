"""Arm-steps per second of the learning vector environment against the number of arms; JSON.

bha_ros.learn.vector_env.ArmVectorEnv on the Reach task (full model with gravity, 10 ms
steps, gateway check, slew limiter, valves, pots and pressure read-back, the estimator),
random actions, for each N of --arms, with the plants stepped in one compiled call per
vector step (bha_ros.model.full.arms.ArmBatch, the default) and, for comparison, each by its
own `FullArmModel.step` (`batched: false`); per N and way: arm-steps per second of wall time
and per second of this process's CPU time (what a core of its own would give: on a loaded
machine the two differ), and where the CPU time went (the plants' steps, the sensors and
estimator, the rest: gateway check, slew limiter, valves, observation, reward, Python, and
the resets of arms whose episode ended). `floor` is the model alone: one compiled
`FullArmModel.run` of 500 steps (no Python per step), the least a step costs without a
compiled entry point that steps many arms at once. With --processes P, P processes each step
their own N arms at the same time and the rates are summed (the machine's cores).

Usage: python bench/learn_throughput.py [--arms 1 4 16 64 256] [--arm-steps 2048]
       [--processes 1] [--estimator-correction]
"""
from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bha_ros.learn.vector_env import ArmVectorEnv  # noqa: E402
from bha_ros.sensed_arm import ArmChain  # noqa: E402

GOAL_ARM_STEPS_PER_S = 20_000
FILES = {"arm_config": ROOT / "config/arm.yaml", "pot_calibration": ROOT / "config/string_pots.yaml"}


def _timed(obj, name: str, totals: dict, key: str) -> None:
    """Wrap obj.name so that its CPU time (this process's) adds to totals[key]."""
    inner = getattr(obj, name)

    def wrapper(*args, **kwargs):
        t = time.process_time()
        try:
            return inner(*args, **kwargs)
        finally:
            totals[key] += time.process_time() - t

    setattr(obj, name, wrapper)


def measure(arms: int, arm_steps: int, correction: bool, seed: int, batched: bool = True) -> dict:
    """One vector environment of `arms` arms stepped for about `arm_steps` arm-steps."""
    envs = ArmVectorEnv(arms, "reach", chain=ArmChain(estimator_correction=correction), batched=batched, **FILES)
    envs.reset(seed=seed)
    rng = np.random.default_rng(seed)
    steps = max(10, arm_steps // arms)
    actions = rng.uniform(-1.0, 1.0, (steps + 2, arms, 6)).astype(np.float32)
    envs.step(actions[0])  # the first compiled call of each arm (kernel arguments built)
    totals = {"plant_s": 0.0, "sensors_estimator_s": 0.0}
    if envs.batch is not None:
        _timed(envs.batch, "step", totals, "plant_s")
    for episode in envs.episodes:
        if envs.batch is None:
            _timed(episode.arm.plant, "step", totals, "plant_s")
        _timed(episode.arm, "_sense", totals, "sensors_estimator_s")
    cpu, wall = time.process_time(), time.perf_counter()
    for k in range(steps):
        envs.step(actions[k + 1])
    wall = time.perf_counter() - wall
    cpu = time.process_time() - cpu
    # the model alone, compiled over a whole sequence: valve-like smooth pressures
    plant = envs.episodes[0].arm.plant
    sequence = np.clip(3.0e4 + np.cumsum(rng.normal(0.0, 1.0e3, (500, 6)), axis=0), 0.0, 1.4e5)
    plant.reset()
    t = time.process_time()
    plant.run(sequence)
    floor_us = (time.process_time() - t) / len(sequence) * 1e6
    done = steps * arms
    plant_s, sense_s = totals["plant_s"], totals["sensors_estimator_s"]
    return {"arms": arms, "batched": batched, "vector_steps": steps, "arm_steps": done, "wall_s": round(wall, 3),
            "cpu_s": round(cpu, 3), "arm_steps_per_s": round(done / wall, 1),
            "arm_steps_per_cpu_s": round(done / cpu, 1),
            "cpu_per_arm_step_us": {"total": round(cpu / done * 1e6, 1), "plant_step": round(plant_s / done * 1e6, 1),
                                    "sensors_estimator": round(sense_s / done * 1e6, 1),
                                    "rest": round((cpu - plant_s - sense_s) / done * 1e6, 1)},
            "floor_model_run_cpu_us_per_step": round(floor_us, 1)}


def _measure_args(args: tuple) -> dict:
    return measure(*args)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", type=int, nargs="+", default=[1, 4, 16, 64, 256])
    ap.add_argument("--arm-steps", type=int, default=2048, help="arm-steps measured per N (default 2048)")
    ap.add_argument("--processes", type=int, default=1, help="processes stepping N arms each at once")
    ap.add_argument("--ways", nargs="+", choices=("batched", "unbatched"), default=["batched", "unbatched"],
                    help="the plants in one compiled call per step, each on its own, or both (default)")
    ap.add_argument("--estimator-correction", action="store_true",
                    help="with the estimator's model correction (the node's default; a static solve per read-back)")
    a = ap.parse_args()
    if a.processes < 1 or min(a.arms) < 1 or a.arm_steps < 1:
        ap.error("--arms, --arm-steps and --processes must be >= 1")
    load_before = os.getloadavg()
    rows = []
    with multiprocessing.get_context("spawn").Pool(a.processes) as pool:
        for n in a.arms:
            for way in a.ways:
                parts = pool.map(_measure_args, [(n, a.arm_steps, a.estimator_correction, 2026 + i, way == "batched")
                                                 for i in range(a.processes)])
                row = dict(parts[0])
                row["processes"] = a.processes
                for key in ("arm_steps_per_s", "arm_steps_per_cpu_s"):
                    row[key] = round(sum(p[key] for p in parts), 1)
                rows.append(row)
                print(f"# N={n} {way}: {row['arm_steps_per_s']} arm-steps/s, {row['arm_steps_per_cpu_s']} per CPU-s",
                      file=sys.stderr)
    best = max(r["arm_steps_per_s"] for r in rows)
    print(json.dumps({
        "what": "ArmVectorEnv (Reach, full model, 10 ms steps), random actions",
        "estimator_correction": a.estimator_correction, "cores": os.cpu_count(),
        "load_1min_before": load_before[0], "load_1min_after": os.getloadavg()[0],
        "goal_arm_steps_per_s": GOAL_ARM_STEPS_PER_S, "best_arm_steps_per_s": best,
        "goal_met": best >= GOAL_ARM_STEPS_PER_S, "results": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
