"""Cost of a model time step against the mesh, and against another revision in the same run.
Prints one JSON object (never asserted in tests).

full: `FullArmModel.step` on a controller-like run (from rest, a new random pressure target
every 0.5 s reached by a 0.2 s ramp, so the pressures change every step) at 3, 6, 12 and 24
elements per bellows of config/arm.yaml (the default mesh is 6); per mesh the median step,
the CPU time per step over the run and its cost per degree of freedom (flat = linear); and
the same run as one `FullArmModel.run` call (the path of simulate_batch).
paper: the per-step path with a new pressure set every step (the valve model slewing, what
the simulator node runs), config/paper.yaml at dt = 1 ms: `PaperModel.step` once per step,
and `PaperModel.advance` in blocks of 10 steps (one publish period of the simulator at
100 Hz), as real-time factors.

With --baseline REV the same measurements run on the code of git revision REV (exported to
a temporary folder, its own numba cache, compiled before timing), alternating with this
checkout (--repeats times each, the faster of the repeats kept: other jobs on the machine
only ever slow a run down), and the JSON gets the ratios baseline / this checkout.

Usage: python bench/model_step_cost.py [--baseline REV] [--repeats 2] [--seconds 2]
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # one core: BLAS single-threaded (set before numpy loads)

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MESHES = (3, 6, 12, 24)
PAPER_BLOCK = 10


def _pressure_run(steps: int, dt: float, top_pa: float, seed: int = 1) -> np.ndarray:
    """(steps, 6) pressures: from zero, a new random target every 0.5 s, 0.2 s ramps."""
    rng = np.random.default_rng(seed)
    out = np.empty((steps, 6))
    previous, target, start = np.zeros(6), rng.uniform(0.0, top_pa, 6), 0
    per_target = int(round(0.5 / dt))
    for k in range(steps):
        if k and k % per_target == 0:
            previous, target, start = out[k - 1], rng.uniform(0.0, top_pa, 6), k
        out[k] = previous + min(1.0, (k - start + 1) * dt / 0.2) * (target - previous)
    return out


def measure(seconds: float) -> dict:
    """The measurements on the code that `bha_ros` imports in this process."""
    import bha_ros
    from bha_ros.model.build import build_model

    full = {}
    for n in MESHES:
        model = build_model(ROOT / "config" / "arm.yaml", elements_per_bellows=n)
        model.reset()
        for _ in range(3):  # compiled code loaded, caches warm
            model.step(np.zeros(6))
        model.reset()
        run = _pressure_run(int(round(seconds / model.dt_s)), model.dt_s, 1.5e5)
        walls = np.empty(len(run))
        cpu0 = time.process_time()
        for k, p in enumerate(run):
            t = time.perf_counter()
            model.step(p)
            walls[k] = time.perf_counter() - t
        cpu = (time.process_time() - cpu0) / len(run)
        full[str(n)] = {"dof": model.structure.ndof, "steps": len(run),
                        "step_us_median": 1e6 * float(np.median(walls)), "step_us_cpu": 1e6 * cpu,
                        "cpu_ns_per_dof": 1e9 * cpu / model.structure.ndof}
        if hasattr(model, "run"):  # the whole sequence in one call (simulate_batch's path)
            model.reset()
            model.run(run[:2])  # compiled code loaded
            model.reset()
            cpu0 = time.process_time()
            model.run(run)
            full[str(n)]["run_us_cpu_per_step"] = 1e6 * (time.process_time() - cpu0) / len(run)
    model = build_model(ROOT / "config" / "paper.yaml")
    dt = model.dt_s
    base = model.params.pressures_pa
    steps = int(round(5 * seconds / dt)) // PAPER_BLOCK * PAPER_BLOCK
    # a new pressure set every step (never one the model's cache holds)
    run = base[None, :] * (1.0 + np.linspace(0.0, 1.0, steps))[:, None]
    paper = {"dt_s": dt, "dof": model.structure.ndof, "steps": steps}
    model.reset()
    model.step(run[0])
    cpu0 = time.process_time()
    for p in run:
        model.step(p)
    cpu = time.process_time() - cpu0
    paper["step_us_cpu"] = 1e6 * cpu / steps
    paper["real_time_factor_step"] = steps * dt / cpu
    if hasattr(model, "advance"):
        model.reset()
        model.advance(run[:PAPER_BLOCK])
        cpu0 = time.process_time()
        for k in range(0, steps, PAPER_BLOCK):
            model.advance(run[k:k + PAPER_BLOCK])
        cpu = time.process_time() - cpu0
        paper["advance_block_steps"] = PAPER_BLOCK
        paper["advance_us_cpu_per_step"] = 1e6 * cpu / steps
        paper["real_time_factor_advance"] = steps * dt / cpu
    return {"code": str(Path(bha_ros.__file__).parent), "full": full, "paper": paper}


def _run_child(code_root: Path, seconds: float) -> dict:
    env = dict(os.environ, PYTHONPATH=str(code_root))
    env.pop("NUMBA_CACHE_DIR", None)  # each tree's own cache, next to its sources
    out = subprocess.run([sys.executable, __file__, "--child", "--seconds", str(seconds)], env=env,
                         capture_output=True, text=True, check=True, cwd=code_root)
    return json.loads(out.stdout)


def _best(runs: list[dict]) -> dict:
    """Per figure the best of the repeats (lowest cost, highest real-time factor)."""
    best = json.loads(json.dumps(runs[0]))
    for run in runs[1:]:
        for n, row in run["full"].items():
            for key in ("step_us_median", "step_us_cpu", "cpu_ns_per_dof", "run_us_cpu_per_step"):
                if key in row:
                    best["full"][n][key] = min(best["full"][n][key], row[key])
        for key, value in run["paper"].items():
            if key.startswith("real_time_factor"):
                best["paper"][key] = max(best["paper"][key], value)
            elif key.endswith("_cpu") or key.endswith("_per_step"):
                best["paper"][key] = min(best["paper"][key], value)
    return best


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", metavar="REV", help="git revision to compare with")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per full-model mesh")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        return measure(args.seconds)
    info = {"benchmark": "model_step_cost", "python": platform.python_version(), "numpy": np.__version__,
            "machine": platform.machine(), "cpus": os.cpu_count(),
            "load_average_1min": os.getloadavg()[0]}
    with tempfile.TemporaryDirectory(prefix="bha-bench-") as tmp:
        tmp_path = Path(tmp)
        current, baseline = [], []
        if args.baseline:
            rev = subprocess.run(["git", "rev-parse", "--short", args.baseline], cwd=ROOT, capture_output=True,
                                 text=True, check=True).stdout.strip()
            info["baseline"] = rev
            tree = tmp_path / "baseline"
            tree.mkdir()
            archive = subprocess.run(["git", "archive", rev], cwd=ROOT, capture_output=True, check=True).stdout
            subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
        for _ in range(args.repeats):
            current.append(_run_child(ROOT, args.seconds))
            if args.baseline:
                baseline.append(_run_child(tree, args.seconds))
    out = dict(info, current=_best(current))
    if baseline:
        old = _best(baseline)
        out["baseline_figures"] = old
        out["speedup"] = {
            "full_step_cpu": {n: old["full"][n]["step_us_cpu"] / row["step_us_cpu"]
                              for n, row in out["current"]["full"].items()},
            "paper_step": out["current"]["paper"]["real_time_factor_step"] / old["paper"]["real_time_factor_step"],
        }
    info["load_average_1min_end"] = os.getloadavg()[0]
    out["load_average_1min_end"] = info["load_average_1min_end"]
    return out


if __name__ == "__main__":
    print(json.dumps(main(), indent=2))
