"""Compile (and cache on disk) the models' numba kernels once, at set-up.

A fresh checkout has no numba cache: the first process to solve the full model compiles
for about 20 s, and processes started together (simulator and controller) would each do
it. Set-up does it once instead, so nodes and tests start in about a second.
"""
import sys
import time
from pathlib import Path

import numpy as np

from bha_ros.identify.simulate import valve_responses
from bha_ros.model.build import build_model
from bha_ros.model.full.model import FullArmModel
from bha_ros.model.paper import PaperModel


def main() -> int:
    start = time.monotonic()
    root = Path(__file__).resolve().parents[1]
    model = build_model(root / "config" / "arm.yaml")
    assert isinstance(model, FullArmModel), "config/arm.yaml must be a `model: full` config"
    pressures = np.array([0.5, 0.1, 0.1, 0.2, 0.2, 0.2]) * 1e5
    model.static(pressures)
    model.tip_jacobian(pressures)
    model.modes(3, pressures)
    model.reset()
    for _ in range(3):
        model.step(pressures)
    model.run(np.tile(pressures, (2, 1)))  # the batch path (kernel.run_steps)
    paper = build_model(root / "config" / "paper.yaml")
    assert isinstance(paper, PaperModel), "config/paper.yaml must be a `model: paper` config"
    paper.advance(np.tile(paper.params.pressures_pa, (3, 1)))
    valve_responses([(0.05, 1.5e6)], np.tile(pressures, (3, 1)), 0.01, None)  # bha identify's valve stage
    print(f"[setup] model kernels compiled and cached ({time.monotonic() - start:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
