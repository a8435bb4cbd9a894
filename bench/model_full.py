"""Benchmark of the `full` model; prints JSON (never asserted in tests).

1. Real-time factor of the whole arm (config/arm.yaml: its mesh, time step, gravity) on a
   controller-like run: 10 s of pressure targets changing every second, each reached by a
   0.2 s ramp, after one second of an instant full-pressure step from rest. Wall and CPU seconds (the CPU figure is
   what one core costs; the wall figure includes other load on the machine). Both
   integrators (`hht`, `adaptive`), consistent mass, paired: their runs alternate, the
   fastest of REPEATS kept each; the lumped mass with the config's integrator.
2. Statics for a controller: a cold solve from rest, a warm-started small change, the tip
   Jacobian.
3. Cost at equal accuracy against PyElastica (bench/elastica_compare.py), in the same run.

With --figures DIR it writes the figures of docs/validation.md ("Full model") instead.

Usage: python bench/model_full.py [--config config/arm.yaml] [--skip-elastica] [--quick]
       python bench/model_full.py --figures docs/figures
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
sys.path.insert(0, str(ROOT / "bench"))

from bha_ros.model.build import build_model  # noqa: E402

REPEATS = 3  # alternated runs per integrator (the machine's noise: docs/performance.md)


def _targets(seconds: int, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(0.0, 1.5e5, size=(seconds, 6))


def real_time_factor(config: str, seconds: int, **overrides) -> dict:
    model = build_model(config, **overrides)
    model.reset()
    dt = model.dt_s
    per_second = int(round(1.0 / dt))
    targets = _targets(seconds)
    previous = np.zeros(6)
    step_times = []
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for s in range(seconds):
        for k in range(1, per_second + 1):
            if s == 0:  # one instant full step, from rest: mid-run (from the pose of target 4), as
                # until 2026-12-24, the resolved motion (hht at 1 ms, adaptive) leaves the model's
                # strain bounds (-0.82 at 5.04 s); only the 10 ms hht step's damping got through it
                command = np.array([1.5e5, 0, 0, 0, 1.5e5, 0])
            else:
                f = min(1.0, k * dt / 0.2)
                command = previous + f * (targets[s] - previous)
            t = time.perf_counter()
            model.step(command)
            step_times.append(time.perf_counter() - t)
        previous = command
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    sim = seconds * per_second * dt
    steps = np.array(step_times)
    return {"dt_s": dt, "elements_per_bellows": model.params.elements_per_bellows,
            "mass_matrix": model.params.mass_matrix, "dof": model.structure.ndof,
            "integrator": model.params.integrator, "substeps": model.substeps,
            "simulated_s": sim, "wall_s": wall, "cpu_s": cpu,
            "real_time_factor_wall": sim / wall, "real_time_factor_cpu": sim / cpu,
            "step_ms_mean": 1e3 * float(steps.mean()), "step_ms_p99": 1e3 * float(np.quantile(steps, 0.99)),
            "step_ms_max": 1e3 * float(steps.max())}


def statics(config: str) -> dict:
    model = build_model(config)
    p = np.array([0.8, 0.2, 0.1, 0.3, 0.1, 0.6]) * 1e5

    def timed(fn, repeat=1):
        t = time.perf_counter()
        for _ in range(repeat):
            out = fn()
        return (time.perf_counter() - t) / repeat * 1e3, out

    cold_ms, snap = timed(lambda: model.static(p))
    rng = np.random.default_rng(2)
    warm = []
    for _ in range(50):
        q = np.clip(p + rng.normal(scale=2000.0, size=6), 0, 1.5e5)
        ms, s = timed(lambda q=q: model.static(q))
        warm.append((ms, s.extra["newton_iterations"]))
        p = q
    jac_ms, _ = timed(lambda: model.tip_jacobian(p), repeat=20)
    warm_ms = np.array([w[0] for w in warm])
    return {"cold_solve_ms": cold_ms, "cold_newton_iterations": snap.extra["newton_iterations"],
            "warm_solve_ms_mean": float(warm_ms.mean()), "warm_solve_ms_max": float(warm_ms.max()),
            "warm_newton_iterations_mean": float(np.mean([w[1] for w in warm])),
            "tip_jacobian_ms": jac_ms}


def figures(config: str, out_dir: Path) -> dict:
    """Backbones and fitted arcs under pressure alone, the end-moment roll-up, workspace."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from bha_ros.analysis.workspace_plot import plot_workspace
    from bha_ros.model.full import workspace
    from bha_ros.model.full.rod import ClampedRod, RodSpec

    out_dir.mkdir(parents=True, exist_ok=True)
    files = {}
    # 1. pressure alone: s1_b1 (and s2_b2 + s2_b3 for the second section), no gravity
    model = build_model(config, gravity=False)
    fig, ax = plt.subplots(figsize=(6.5, 6))
    for bar in (0.25, 0.5, 1.0, 1.5):
        p = np.array([bar, 0, 0, 0, bar / 2, bar / 2]) * 1e5
        snap = model.static(p)
        for nodes in snap.node_positions_m:
            ax.plot(nodes[:, 0], nodes[:, 2], "-o", ms=2, lw=0.8, color="0.6")
        x, q = model._eq.x, model._eq.q
        for s, arc in enumerate(model.section_arcs(snap)):
            base = model.layout.plate_masters[s]
            t = np.linspace(0.0, arc.length_m, 60)
            k = max(arc.curvature_1_m, 1e-12)
            local = np.stack([(1 - np.cos(k * t)) / k * np.cos(arc.plane_rad),
                              (1 - np.cos(k * t)) / k * np.sin(arc.plane_rad), np.sin(k * t) / k], axis=1)
            world = x[base] + local @ q[base].T
            ax.plot(world[:, 0], world[:, 2], "-", lw=2, color=f"C{s}",
                    label=f"fitted arc, section {s + 1}" if bar == 0.25 else None)
        ax.annotate(f"{bar:g} bar", snap.tip_position_m[[0, 2]], fontsize=8)
    ax.set(xlabel="x (m)", ylabel="z (m)", aspect="equal",
           title="Pressure alone (no gravity): bellows backbones (grey)\n"
                 "and constant-curvature arcs fitted per section")
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    files["pcc"] = str(out_dir / "full_pcc_arcs.png")
    fig.savefig(files["pcc"], dpi=110)
    plt.close(fig)
    # 2. end-moment roll-up of the equivalent rod
    ei, mass, length = 3 * 155000.0 * np.pi * 0.0341**3 * 0.0007, 3 * 1.643, 2 * 0.1014
    fig, ax = plt.subplots(figsize=(5.5, 5))
    for turns in (0.25, 0.5, 0.75, 1.0):
        rod = ClampedRod(RodSpec(length, ei, mass, elements=24))
        moment = 2 * np.pi * turns * ei / length
        nodes = rod.static(np.array([0, 0, 0, 0, moment, 0]), load_steps=int(8 * turns))
        radius = ei / moment
        phi = np.linspace(0, 2 * np.pi, 200)
        ax.plot(radius - radius * np.cos(phi), radius * np.sin(phi), "k:", lw=0.8)
        ax.plot(nodes[:, 0], nodes[:, 2], "o-", ms=3, label=f"M L / (2 pi EI) = {turns:g}")
    ax.set(xlabel="x (m)", ylabel="z (m)", aspect="equal",
           title="End moment on a clamped rod, 24 elements:\nFE nodes and the exact circles (dotted)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    files["rollup"] = str(out_dir / "full_rollup.png")
    fig.savefig(files["rollup"], dpi=110)
    plt.close(fig)
    # 3. workspace with gravity
    ws = workspace.sample_workspace(build_model(config), 512)
    files["workspace"] = str(plot_workspace(ws.tip_m[ws.stable], out_dir / "full_workspace.png",
                                            "Reachable tip set, config/arm.yaml, 512 samples of 0-1.5 bar, gravity"))
    files["workspace_summary"] = ws.summary()
    return files


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(ROOT / "config" / "arm.yaml"))
    parser.add_argument("--skip-elastica", action="store_true")
    parser.add_argument("--quick", action="store_true", help="shorter runs (smoke test of the script)")
    parser.add_argument("--figures", metavar="DIR", help="write the validation figures to DIR instead")
    args = parser.parse_args(argv)
    if args.figures:
        return figures(args.config, Path(args.figures))
    seconds = 4 if args.quick else 10
    runs: dict[str, list[dict]] = {"hht": [], "adaptive": []}
    for _ in range(REPEATS):
        for integrator, kept in runs.items():
            kept.append(real_time_factor(args.config, seconds, integrator=integrator))
    out = {
        "real_time": min(runs["hht"], key=lambda r: r["cpu_s"]),
        "real_time_adaptive": min(runs["adaptive"], key=lambda r: r["cpu_s"]),
        "real_time_lumped_mass": real_time_factor(args.config, seconds, mass="lumped"),
        "statics": statics(args.config),
    }
    if not args.skip_elastica:
        import elastica_compare
        out["elastica"] = elastica_compare.main(["--quick"] if args.quick else [])
    return out


if __name__ == "__main__":
    print(json.dumps(main(), indent=2))
