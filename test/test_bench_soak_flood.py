"""The short forms of bench/soak.py and bench/flood.py, run as a user runs them: no invalid
value ever forwarded, nothing lost on the suite's own paths (soak); and the flood's
leak detector itself, on made-up forwarded streams."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ros_harness import node_env

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
from flood import count_invalid, given_channels, make_setpoint  # noqa: E402


def run_bench(script: str, *args: str, domain_id: int) -> dict:
    result = subprocess.run([sys.executable, f"bench/{script}", *args], cwd=ROOT, env=node_env(domain_id),
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    return json.loads(result.stdout)


@pytest.mark.ros
def test_short_soak_forwards_nothing_invalid_and_loses_nothing(ros_domain_id):
    out = run_bench("soak.py", "--duration", "20", "--hold", "4", domain_id=ros_domain_id)
    assert out["invalid_forwarded"] == 0
    assert out["lost"] == {"bag": {"/bha/arm_state": 0, "/bha/pressure_setpoint": 0}, "gateway": 0}
    assert out["targets"] == 5 and out["setpoints_seen"] > 100 and out["forwarded"] > 100


@pytest.mark.ros
def test_short_flood_forwards_nothing_invalid(ros_domain_id):
    out = run_bench("flood.py", "--duration", "8", domain_id=ros_domain_id)
    assert out["invalid_forwarded"] == 0
    assert out["accepted"] > 1000 and out["forwarded"] > 1000
    assert set(out["rejected_by_reason"]) >= {"count", "unknown_name", "duplicate_name", "missing_name",
                                              "not_finite", "negative", "above_max"}
    assert all(out["rejected_by_reason"][k] > 0 for k in ("count", "not_finite", "negative", "above_max"))


def test_leak_detector_counts_what_no_valid_set_point_explains():
    valid = [(0.0, (0.0,) * 6), (1.0, (10_000.0,) * 6), (2.0, (20_000.0, 0.0, 0.0, 0.0, 0.0, 150_000.0))]
    ok = [np.full(6, 5_000.0), np.full(6, 10_000.0), np.array([20_000.0, 0, 0, 0, 0, 150_000.0])]
    assert count_invalid([1.1, 1.2, 2.1], ok, valid) == 0            # a slew step, then targets
    leaks = [np.full(6, 10_500.0),                                    # an invalid set-point's mark
             np.array([10_000.0, 10_000.0, 10_000.0, 10_000.0, 10_000.0, np.nan]),
             np.array([0.0, 0.0, 0.0, 0.0, 0.0, 150_001.0]),
             np.full(6, 30_000.0),                                    # beyond every valid target
             np.full(5, 0.0)]
    for cmd in leaks:
        assert count_invalid([1.1, 2.5], [np.full(6, 10_000.0), cmd], valid) == 1, cmd
    assert count_invalid([5.0], [np.full(6, 10_000.0)], valid) == 1  # its target is too long ago


def test_the_flood_sends_every_form_and_its_validity_is_the_gateways():
    from bha_ros.command.validate import Rejection, validate_setpoint
    from bha_ros.names import CHANNEL_NAMES
    from bha_ros.units import HARDWARE_MAX_PRESSURE_PA

    rng = np.random.default_rng(3)
    kinds = set()
    for _ in range(400):
        valid = bool(rng.random() < 0.5)
        names, values, kind = make_setpoint(rng, valid)
        kinds.add(kind)
        result = validate_setpoint(names, values, CHANNEL_NAMES, HARDWARE_MAX_PRESSURE_PA, np.full(8, np.nan))
        assert isinstance(result, Rejection) != valid, (kind, names, values)
        if valid:  # what the gateway takes from it, NaN (the set-point in force) where it gives nothing
            np.testing.assert_array_equal(result, given_channels(names, values))
    assert {"bellows", "bellows_named", "all_eight", "end_effector", "partial_bellows"} <= kinds


def test_leak_detector_explains_eight_channels_one_by_one():
    nan = float("nan")
    valid = [(0.0, (0.0,) * 8), (1.0, (10_000.0,) * 6 + (nan, nan)), (1.2, (nan,) * 6 + (nan, 20_000.0))]
    ok = [np.array([10_000.0] * 6 + [0.0, 0.0]), np.array([10_000.0] * 6 + [0.0, 20_000.0])]
    assert count_invalid([1.1, 1.3], ok, valid) == 0  # the bellows, then the gripper alone (bellows kept)
    # A valid bellows set-point lost on the way: the gripper's one still explains its command.
    assert count_invalid([1.3], [np.array([0.0] * 7 + [20_000.0])], valid) == 0
    leak = np.array([10_000.0] * 6 + [20_000.0, 20_000.0])  # rotation: nobody asked for it
    assert count_invalid([1.1, 1.3], [ok[0], leak], valid) == 1
