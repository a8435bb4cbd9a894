"""Real-time factor of the paper model at dt = 1 ms, headless, on one core. Prints one JSON object.

Three ways to advance the Table 1 scenario (config/paper.yaml, 9 elements per bellows):
- run_constant: the constant-input fast path (modal form of the same HHT steps, tip at
  every step); timed from a freshly built model, so its one-off set-up is included;
- step: `ArmModel.step` once per 1 ms with constant pressures (what `bha simulate` does);
- step, changing pressures: every step a new pressure set (valves slewing), so the matrices
  are rebuilt and refactored every step;
- advance, changing pressures: the same steps in blocks of 10 (`PaperModel.advance`, one
  call per publish period of the simulator node at 100 Hz): the simulator node's path.
Each figure is the fastest of five repeats, wall and CPU time. Usage: python bench/model_paper.py [--config PATH]
"""
from __future__ import annotations

import os

# One core: keep BLAS single-threaded (set before numpy loads).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy  # noqa: E402

from bha_ros.model.build import build_model  # noqa: E402

REPEATS = 5


def timed(fn) -> np.ndarray:
    """Fastest wall and CPU time (s) of REPEATS calls: other jobs on the machine only ever slow
    a run down (on two hyperthreads a busy sibling halves the speed), so the fastest is the
    code's own cost. The CPU time of this process is what one core costs."""
    walls, cpus = [], []
    for _ in range(REPEATS):
        start, cpu = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - start)
        cpus.append(time.process_time() - cpu)
    return np.array([min(walls), min(cpus)])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(Path(__file__).resolve().parents[1] / "config" / "paper.yaml"))
    parser.add_argument("--run-seconds", type=float, default=100.0, help="simulated time of the run_constant case")
    parser.add_argument("--step-seconds", type=float, default=5.0, help="simulated time of the step cases")
    args = parser.parse_args()

    probe = build_model(args.config)
    dt = probe.dt_s
    pressures = probe.params.pressures_pa
    run_steps = int(round(args.run_seconds / dt))
    step_steps = int(round(args.step_seconds / dt))

    def run_constant() -> None:
        build_model(args.config).run_constant(run_steps, pressures)

    def build_only() -> None:
        build_model(args.config)

    def stepping() -> None:
        model = build_model(args.config)
        for _ in range(step_steps):
            model.step(pressures)

    ramp = pressures[None, :] * (1.0 + np.linspace(0.0, 1.0, step_steps))[:, None]

    def stepping_changing() -> None:
        model = build_model(args.config)
        for p in ramp:
            model.step(p)

    def advancing_changing() -> None:
        model = build_model(args.config)
        for k in range(0, step_steps, 10):
            model.advance(ramp[k:k + 10])

    build = timed(build_only)
    run_wall, run_cpu = timed(run_constant) - build
    step_wall, step_cpu = timed(stepping) - build
    changing_wall, changing_cpu = timed(stepping_changing) - build
    advance_wall, advance_cpu = timed(advancing_changing) - build
    sim = step_steps * dt
    print(json.dumps({
        "benchmark": "model_paper",
        "real_time_factor": run_steps * dt / run_wall,
        "real_time_factor_cpu": run_steps * dt / run_cpu,
        "real_time_factor_step": sim / step_wall,
        "real_time_factor_step_cpu": sim / step_cpu,
        "real_time_factor_step_changing_pressures": sim / changing_wall,
        "real_time_factor_step_changing_pressures_cpu": sim / changing_cpu,
        "real_time_factor_advance_changing_pressures": sim / advance_wall,
        "real_time_factor_advance_changing_pressures_cpu": sim / advance_cpu,
        "dt_s": dt,
        "dofs": probe.structure.ndof,
        "steps": run_steps,
        "wall_s": run_wall,
        "step_steps": step_steps,
        "step_us": 1e6 * step_wall / step_steps,
        "step_changing_pressures_us": 1e6 * changing_wall / step_steps,
        "advance_changing_pressures_us_per_step": 1e6 * advance_wall / step_steps,
        "load_average_1min": os.getloadavg()[0],
        "model_build_s": float(build[0]),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "machine": platform.machine(),
    }))


if __name__ == "__main__":
    main()
