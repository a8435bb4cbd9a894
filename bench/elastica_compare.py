"""The `full` model's elements against PyElastica (Cosserat rods), reproducibly; prints JSON.

Problem (docs/validation.md, reference problems): the arm reduced to its equivalent single rod, 3 EI, 3 m, length 2 L
of one bellows, clamped; a tip force along x switched on over 1 ms, large enough for
about 45 deg of static tip rotation; 1 s of undamped dynamics.

1. Agreement: static tip (mean over whole periods of the undamped response to a small
   force) and first frequency (period of that response), each solver converged.
2. Cost at equal accuracy: each solver at the coarsest mesh and largest step that keep its
   tip trajectory within 1 % (of the tip deflection amplitude) of its own converged
   reference; wall seconds per simulated second (the fastest of six timings of that
   candidate), PyElastica's numba compile time apart. The full model twice, in the same
   run: its fixed step (`hht`, one Python call a step) and its error-controlled integrator
   (`adaptive`: ClampedRod.run_adaptive, one compiled call for the ramp and one for the
   rest, candidates by local error tolerance instead of step; its error taken at its own
   substeps' ends, as every solver's at its own output times).

PyElastica pitfalls handled (docs/validation.md, reference problems): its clamp acts at the middle of the first
element, so the rod is built with length L 2n / (2n - 1) starting at -dl/2; it has shear
and rotary inertia, so the comparison uses a thin rod (radius 5 mm, error about 0.15 %)
with the shear modulus given explicitly; its integrate() prints, so the stepper is called
directly. The cost comparison runs at every --radii value (default 5 mm and 1 cm: the
thicker rod's shear and rotary inertia stiffen its highest modes, so PyElastica's explicit
step must shrink); the full model's candidates do not depend on it and run once.

Usage: python bench/elastica_compare.py [--quick] [--radii 0.005 0.01]
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bha_ros.model.full.rod import ClampedRod, RodSpec  # noqa: E402
from bha_ros.progress import bar  # noqa: E402

EI = 3 * 155000.0 * math.pi * 0.0341**3 * 0.0007   # N m^2, three bellows (Behl et al. Table 1)
MASS = 3 * 1.643                                    # kg/m
LENGTH = 2 * 0.1014                                 # m
RADIUS = 0.005                                      # m, thin: Cosserat shear error ~0.15 %
RAMP_S = 1e-3
DURATION_S = 1.0
TOLERANCE = 0.01
ADAPTIVE_ALPHA = -0.05  # a little numerical damping: the unresolved modes then stop driving the error control


# ---- the full model's rod ----------------------------------------------------------------
BEST_REPEATS = 5  # extra timings of each solver's cheapest candidate


def full_run(elements: int, dt: float, force: float, duration: float = DURATION_S):
    """Tip positions (steps+1, 3) at t = k dt, and wall seconds of the stepping."""
    rod = ClampedRod(RodSpec(LENGTH, EI, MASS, elements=elements, consistent_mass=True), hht_alpha=0.0)
    rod.start_dynamics()
    steps = int(round(duration / dt))
    tips = np.empty((steps + 1, 3))
    tips[0] = rod.x[-1]
    start = time.perf_counter()
    for k in range(1, steps + 1):
        ramp = min(1.0, k * dt / RAMP_S)
        tips[k] = rod.step(dt, np.array([ramp * force, 0.0, 0.0, 0.0, 0.0, 0.0]))
    return np.arange(steps + 1) * dt, tips, time.perf_counter() - start


def full_adaptive_run(elements: int, tolerance_m: float, force: float, duration: float = DURATION_S):
    """As full_run, by error-controlled substeps of local error tolerance_m (m): the force
    ramp as one span, the constant force as the other. Tip positions at t = 0 and every
    substep's end, those times, and wall seconds."""
    rod = ClampedRod(RodSpec(LENGTH, EI, MASS, elements=elements, consistent_mass=True), hht_alpha=ADAPTIVE_ALPHA)
    rod.start_dynamics()
    start_tip = rod.x[-1].copy()
    wrench = np.array([force, 0.0, 0.0, 0.0, 0.0, 0.0])
    start = time.perf_counter()
    t1, x1 = rod.run_adaptive(RAMP_S, wrench, tolerance_m)
    t2, x2 = rod.run_adaptive(duration - RAMP_S, wrench, tolerance_m)
    wall = time.perf_counter() - start
    return np.concatenate([[0.0], t1, RAMP_S + t2]), np.concatenate([[start_tip], x1, x2]), wall


def full_static_tip_rotation(force: float, elements: int = 32) -> float:
    rod = ClampedRod(RodSpec(LENGTH, EI, MASS, elements=elements))
    rod.static(np.array([force, 0.0, 0.0, 0.0, 0.0, 0.0]), load_steps=2)
    t = rod.tip_rotation()[:, 2]
    return math.atan2(t[0], t[2])


# ---- PyElastica ----------------------------------------------------------------------------
def elastica_run(elements: int, dt: float, force: float, duration: float = DURATION_S,
                 radius: float = RADIUS):
    """Tip positions at t = k dt of the equivalent Cosserat rod of this radius (m), and wall
    seconds."""
    import elastica as ea

    class Sim(ea.BaseSystemCollection, ea.Constraints, ea.Forcing):
        pass

    area = math.pi * radius**2
    youngs = EI / (math.pi * radius**4 / 4.0)
    n = elements
    length = LENGTH * 2 * n / (2 * n - 1)  # clamp at the middle of element 0
    dl = length / n
    sim = Sim()
    rod = ea.CosseratRod.straight_rod(
        n, np.array([0.0, 0.0, -dl / 2.0]), np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]),
        length, radius, MASS / area, youngs_modulus=youngs, shear_modulus=youngs / 3.0)
    sim.append(rod)
    sim.constrain(rod).using(ea.OneEndFixedBC, constrained_position_idx=(0,), constrained_director_idx=(0,))
    sim.add_forcing_to(rod).using(ea.EndpointForces, np.zeros(3), np.array([force, 0.0, 0.0]), ramp_up_time=RAMP_S)
    sim.finalize()
    stepper = ea.PositionVerlet()
    steps = int(round(duration / dt))
    tips = np.empty((steps + 1, 3))
    tips[0] = rod.position_collection[:, -1]
    t = np.float64(0.0)
    start = time.perf_counter()
    for k in range(1, steps + 1):
        t = stepper.step(sim, t, np.float64(dt))
        tips[k] = rod.position_collection[:, -1]
    return np.arange(steps + 1) * dt, tips, time.perf_counter() - start


# ---- comparison ------------------------------------------------------------------------------
def trajectory_error(times, tips, ref_times, ref_tips) -> float:
    """Max distance from the reference tip path at the solver's own output times, as a
    fraction of the reference's tip deflection amplitude; inf if it blew up."""
    if not np.all(np.isfinite(tips)) or np.abs(tips).max() > 10 * LENGTH:
        return math.inf
    ref = np.stack([np.interp(times, ref_times, ref_tips[:, i]) for i in range(3)], axis=1)
    amplitude = np.linalg.norm(ref_tips - ref_tips[0], axis=1).max()
    return float(np.linalg.norm(tips - ref, axis=1).max() / amplitude)


def period_and_mean(times, x) -> tuple[float, float]:
    """Period (s) from upward crossings of the mean, and the mean over whole periods (m)."""
    mean = x.mean()
    up = np.flatnonzero((x[:-1] < mean) & (x[1:] >= mean))
    crossings = times[up] + (mean - x[up]) / (x[up + 1] - x[up]) * (times[1] - times[0])
    period = float(np.diff(crossings).mean())
    whole = (times >= crossings[0]) & (times < crossings[-1])
    return period, float(x[whole].mean())


def cheapest(run, meshes, steps, force, ref, knob="dt_s"):
    """For each mesh the largest step (or other knob, coarse to fine) within TOLERANCE; the
    cheapest of those overall, its cost then timed again as the fastest of BEST_REPEATS runs
    (a full-model candidate takes about 10 ms, so one timing carries the machine's noise)."""
    tried, best = [], None
    candidates = bar(None, "elastica_compare: candidates", "run")
    for n in meshes:
        for dt in steps:
            times, tips, wall = run(n, dt, force)
            candidates.update(1)
            err = trajectory_error(times, tips, *ref)
            tried.append({"elements": n, knob: dt, "steps": len(times) - 1, "error": err,
                          "wall_s_per_sim_s": wall / DURATION_S})
            if err <= TOLERANCE:
                if best is None or wall < best["wall_s_per_sim_s"] * DURATION_S:
                    best = dict(tried[-1])
                break
    candidates.close()
    if best is not None:
        walls = [run(best["elements"], best[knob], force)[2] for _ in range(BEST_REPEATS)]
        best["wall_s_per_sim_s"] = min(walls + [best["wall_s_per_sim_s"] * DURATION_S]) / DURATION_S
        best["timed_runs"] = BEST_REPEATS + 1
    return best, tried


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer candidates (for a smoke run)")
    parser.add_argument("--radii", type=float, nargs="+", default=[0.005, 0.01], metavar="M",
                        help="PyElastica rod radii of the cost comparison, m")
    args = parser.parse_args(argv)

    # numba compile time of PyElastica, apart (first tiny run)
    start = time.perf_counter()
    elastica_run(6, 1e-4, 0.1, duration=1e-3)
    compile_s = time.perf_counter() - start

    # 1. agreement, small force (linear regime): static tip and first frequency
    small = 1e-3
    beta1 = brentq(lambda x: math.cos(x) * math.cosh(x) + 1.0, 1.5, 2.5, xtol=1e-14)
    exact_f1 = beta1**2 / (2 * math.pi) * math.sqrt(EI / (MASS * LENGTH**4))
    f_times, f_tips, _ = full_run(32, 1e-3, small, duration=3.0)
    e_times, e_tips, _ = elastica_run(50, 4e-5, small, duration=3.0)
    f_period, f_mean = period_and_mean(f_times, f_tips[:, 0])
    e_period, e_mean = period_and_mean(e_times, e_tips[:, 0])
    rod = ClampedRod(RodSpec(LENGTH, EI, MASS, elements=32, consistent_mass=True))
    f_static = rod.static(np.array([small, 0, 0, 0, 0, 0]))[-1, 0]
    agreement = {
        "force_n": small,
        "analytic": {"static_tip_m": small * LENGTH**3 / (3 * EI), "f1_hz": exact_f1},
        "full": {"static_tip_m": float(f_static), "mean_tip_m": f_mean, "f1_hz": 1 / f_period,
                 "f1_modal_hz": float(rod.modes(1)[0])},
        "pyelastica": {"mean_tip_m": e_mean, "f1_hz": 1 / e_period, "elements": 50, "dt_s": 4e-5},
    }
    agreement["static_tip_difference"] = e_mean / float(f_static) - 1
    agreement["f1_difference"] = (1 / e_period) / (1 / f_period) - 1

    # 2. cost at equal accuracy, large force (about 45 deg static tip rotation)
    force = 1.7 * EI / LENGTH**2
    rotation = math.degrees(full_static_tip_rotation(force))
    full_ref = full_run(16, 2.5e-4, force)
    full_meshes = [2, 3, 4, 6, 8] if not args.quick else [2, 3]
    full_steps = [0.04, 0.028, 0.02, 0.014, 0.01, 0.007, 0.006, 0.005, 0.0042, 0.0035, 0.003, 0.0025, 0.0018]
    el_meshes = [6, 8, 10, 15, 18, 20, 25, 30] if not args.quick else [10]
    el_steps = [1e-3, 7e-4, 5e-4, 3.5e-4, 3e-4, 2.5e-4, 2.1e-4, 1.8e-4, 1.5e-4, 1.25e-4, 1.05e-4, 9e-5,
                6e-5, 4e-5, 3e-5, 2e-5]
    full_best, full_tried = cheapest(full_run, full_meshes, full_steps, force, full_ref[:2])
    adaptive_meshes = [3, 4, 6] if not args.quick else [3]
    adaptive_tolerances = [1e-3, 5e-4, 3e-4, 2e-4, 1.5e-4, 1e-4, 7e-5, 5e-5, 3e-5, 2e-5, 1e-5]
    full_adaptive_run(3, 1e-3, force)  # the compile of run_adaptive's kernels, apart
    adaptive_best, adaptive_tried = cheapest(full_adaptive_run, adaptive_meshes, adaptive_tolerances, force,
                                             full_ref[:2], knob="tolerance_m")
    per_radius = {}
    for radius in args.radii:
        def run(n, dt, f, radius=radius):
            return elastica_run(n, dt, f, radius=radius)

        el_ref = elastica_run(80 if not args.quick else 40, 1e-5, force, radius=radius)
        el_best, el_tried = cheapest(run, el_meshes, el_steps, force, el_ref[:2])
        per_radius[f"{radius:g}"] = {
            "references_differ_by": trajectory_error(full_ref[0], full_ref[1], el_ref[0], el_ref[1]),
            "pyelastica": {"best": el_best, "reference_wall_s": el_ref[2], "tried": el_tried},
            "cost_ratio_pyelastica_over_full": (el_best["wall_s_per_sim_s"] / full_best["wall_s_per_sim_s"]
                                                if full_best and el_best else None),
            "cost_ratio_pyelastica_over_full_adaptive": (
                el_best["wall_s_per_sim_s"] / adaptive_best["wall_s_per_sim_s"] if adaptive_best and el_best else None),
        }
    result = {
        "problem": {"EI_nm2": EI, "mass_per_length_kg_m": MASS, "length_m": LENGTH,
                    "pyelastica_radius_m_agreement": RADIUS, "duration_s": DURATION_S, "ramp_s": RAMP_S,
                    "tolerance": TOLERANCE},
        "agreement_small_load": agreement,
        "cost": {
            "force_n": force, "static_tip_rotation_deg": rotation,
            "full": {"best": full_best, "reference_wall_s": full_ref[2], "tried": full_tried},
            "full_adaptive": {"best": adaptive_best, "hht_alpha": ADAPTIVE_ALPHA, "tried": adaptive_tried},
            "pyelastica_numba_compile_s": compile_s,
            "by_pyelastica_radius_m": per_radius,
        },
    }
    return result


if __name__ == "__main__":
    print(json.dumps(main(), indent=2))
