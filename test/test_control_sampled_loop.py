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

from bha_ros.analysis.step_response import step_metrics
from bha_ros.control.sampled_loop import CAN_PATH, LoopTiming, SampledLoop
from bha_ros.control.tip_controller import ESTIMATE_FILTER_S, ControllerGains
from bha_ros.estimation.accuracy import wrong_model
from bha_ros.model.build import build_model
from bha_ros.model.full.model import FullArmModel
from bha_ros.sensed_arm import ArmChain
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


# Issue 24's goal is 2 mm settled, not met: the true error at the end of a hold carries the
# estimate's error (1-2 mm, docs/validation.md), and bench/control_benchmark.py's 20 seeds per
# backend end as far as 5.6 mm. These three seeds on the shared arm chain (with the CAN path's
# jitter drawn from the episode's generator) end their holds at up to 2.51 mm (integral,
# seed 1) and 1.94 mm (mpc, seed 0): checked against 3 mm for both, a regression guard, not
# the goal; the benchmark counts the runs over 2 mm.
SETTLED_M = {"integral": 3e-3, "mpc": 3e-3}
GOAL_OVERSHOOT = 0.05  # of the step
GOAL_PATH_M = 5e-3


@pytest.mark.parametrize("law,seed", [("integral", 0), ("integral", 1), ("mpc", 0)])
def test_the_can_path_on_seeded_runs_within_overshoot_path_and_settled_bounds(law, seed):
    """As bench/control_benchmark.py's runs (issue 24's overshoot and path goals; its 2 mm settled goal is
    not met, see SETTLED_M): the CAN path's latency and
    jitter, the controller's and the estimator's model the plant's; from rest through three
    seeded targets, 3 s each: every true error at the end of its hold within 3 mm (see
    SETTLED_M), overshoot within 5 % of the step, the tip within 5 mm of the straight line
    start -> target."""
    params = build_model(ARM).params
    loop = SampledLoop(FullArmModel(params), FullArmModel(params), FullArmModel(params),
                       load_pot_calibration("config/string_pots.yaml"), LoopTiming(chain=ArmChain(**CAN_PATH)),
                       ControllerGains(filter_s=ESTIMATE_FILTER_S, law=law), seed=seed)
    loop.run(0.2)
    rng = np.random.default_rng(seed)
    plant = FullArmModel(params)
    targets = [plant.static(rng.uniform(0.0, 1.0e5, 6)).tip_position_m.copy() for _ in range(3)]
    starts = []
    for target in targets:
        starts.append(loop.time_s)
        loop.set_target(target)
        loop.run(SETTLE_S)
    t, tip = np.asarray(loop.trace.time_s), np.asarray(loop.trace.true_tip_m)
    for start, target in zip(starts, targets):
        m = step_metrics(t, tip, target, start, start + SETTLE_S - 1e-6)
        print(f"{law} seed {seed}: step {m.step_m * 1e3:.0f} mm, settled {m.settled_error_m * 1e3:.2f} mm, overshoot "
              f"{100 * m.overshoot_m / m.step_m:.1f} %, off the line {m.path_deviation_m * 1e3:.2f} mm")
        assert m.settled_error_m <= SETTLED_M[law]
        assert m.overshoot_m <= GOAL_OVERSHOOT * m.step_m
        assert m.path_deviation_m <= GOAL_PATH_M
