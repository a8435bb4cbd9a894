"""The tip loop with the hardware's delays, without DDS: deterministic (bha_ros.control.sampled_loop).

Plant: the full model with gravity, valves (50 ms lag, rate limit), gateway slew limiter;
sensors: pots at 20 Hz (10-bit counts, noise), pressure read-back at 20 Hz (whole mbar,
noise, 20 ms old); the estimator's own code (pressure-aided filter, model correction at the
read-back); the controller with its node's defaults and its model wrong as in the DDS tests
(axial stiffness +20 %, area -20 %, bending and torsion +20 %). Errors against the plant's
true tip.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bha_ros.control.sampled_loop import LoopTiming, SampledLoop
from bha_ros.estimation.accuracy import wrong_model
from bha_ros.model.build import build_model
from bha_ros.model.full.model import FullArmModel
from bha_ros.sensors.calibration_file import load_pot_calibration

ARM = "config/arm.yaml"
SETTLE_S = 3.0
TOLERANCE_M = 5e-3
UNREACHABLE_M = np.array([0.5, 0.0, 0.1])


def _loop(timing: LoopTiming | None = None) -> SampledLoop:
    params = build_model(ARM).params
    loop = SampledLoop(FullArmModel(params), FullArmModel(params), wrong_model(params, gravity=True),
                       load_pot_calibration("config/string_pots.yaml"), timing)
    loop.run(0.2)  # the first readings reach the estimator
    return loop


def _targets(count: int, seed: int) -> list[np.ndarray]:
    """Tips of the plant's own model at random pressures within 0..1 bar (as test_closed_loop)."""
    plant = build_model(ARM)
    rng = np.random.default_rng(seed)
    return [plant.static(rng.uniform(0.0, 1.0e5, 6)).tip_position_m.copy() for _ in range(count)]


def _errors_after(loop: SampledLoop, targets) -> list[float]:
    out = []
    for target in targets:
        loop.set_target(target)
        loop.run(SETTLE_S)
        out.append(float(np.linalg.norm(loop.true_tip_m() - target)))
    return out


def _hold_spread(loop: SampledLoop, seconds: float) -> tuple[float, float]:
    """Largest distance of the true tip from its mean (m) and largest command spread (Pa)
    over the next `seconds`."""
    start = loop.time_s
    loop.run(seconds)
    held = loop.trace.since(start)
    tips, commands = held["true_tip_m"], held["command_pa"]
    return (float(np.linalg.norm(tips - tips.mean(axis=0), axis=1).max()),
            float((commands.max(axis=0) - commands.min(axis=0)).max()))


@pytest.fixture(scope="module")
def settled():
    loop = _loop()
    errors = _errors_after(loop, _targets(10, seed=2026))
    return loop, errors


def test_ten_seeded_targets_within_5mm_after_3s_with_the_wrong_model(settled):
    _, errors = settled
    print("true tip errors after 3 s (mm):", " ".join(f"{e * 1e3:.2f}" for e in errors))
    assert max(errors) <= TOLERANCE_M, [f"{e * 1e3:.2f} mm" for e in errors]


def test_holding_a_target_does_not_oscillate(settled):
    loop, _ = settled
    swing_m, command_spread_pa = _hold_spread(loop, 3.0)
    print(f"hold: tip swing {swing_m * 1e3:.2f} mm, command spread {command_spread_pa:.0f} Pa")
    # The estimate's noise (pots: 1.6 mm a count) drives a wander of about a millimetre; a
    # limit cycle of the loop swings by centimetres and tens of mbar.
    assert swing_m < 2e-3
    assert command_spread_pa < 2e3


def test_unreachable_then_reachable_without_windup():
    loop = _loop()
    loop.set_target(UNREACHABLE_M)
    loop.run(SETTLE_S)
    assert np.linalg.norm(loop.true_tip_m() - UNREACHABLE_M) > 0.1
    # It went to the nearest point it could reach, and holds there.
    assert np.linalg.norm(loop.true_tip_m() - loop.controller.ff.reference_m) <= TOLERANCE_M
    target = _targets(1, seed=11)[0]
    assert _errors_after(loop, [target])[0] <= TOLERANCE_M


def test_latency_margin_and_the_latency_that_rings_the_loop():
    """0.1 s of computing latency between the pots and the controller (a loaded machine)
    still settles within the bound; 0.3 s rings (the check can see it)."""
    targets = _targets(3, seed=2026)
    tolerated = _errors_after(_loop(replace(LoopTiming(), estimate_latency_s=0.1)), targets)
    ringing = _loop(replace(LoopTiming(), estimate_latency_s=0.3))
    _errors_after(ringing, targets)
    swing_m, _ = _hold_spread(ringing, 2.0)
    print("0.1 s latency (mm):", " ".join(f"{e * 1e3:.2f}" for e in tolerated),
          f"; 0.3 s latency: swing {swing_m * 1e3:.1f} mm")
    assert max(tolerated) <= TOLERANCE_M
    assert swing_m > 10e-3
