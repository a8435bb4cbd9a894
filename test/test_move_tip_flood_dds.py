"""A MoveTip flood (bench/move_tip_flood.py, 3 s at 200 goals/s) cannot stall the control loop:
set-points keep flowing at the controller's rate, excess goals are rejected, every accepted
goal gets a result and the too-short ones are refused."""
from __future__ import annotations

import pytest
from test_bench_soak_flood import run_bench

pytestmark = pytest.mark.ros

# Largest gap between two set-points during the flood, s: five 50 Hz periods. Idle, the
# controller's gaps stay within 1.5 periods; a stalled loop (a solve on the control thread)
# left gaps of seconds. The margin is for a machine other engineers load at the same time.
MAX_SETPOINT_GAP_S = 0.1


def test_goal_flood_keeps_setpoints_flowing_and_ends_every_accepted_goal(ros_domain_id):
    out = run_bench("move_tip_flood.py", "--duration", "3", "--rate", "200", domain_id=ros_domain_id)
    assert out["sent"] >= 550, out                     # the flood really was ~200 goals/s
    assert out["no_response"] == 0, out
    assert out["rejected"] > 0 and out["accepted"] > 0, out
    assert out["with_result"] == out["accepted"], out
    short = out["short_goal"]
    assert short["accepted"] and short["status"] == "aborted", out
    assert short["message"].startswith("duration: 1e-09 not allowed: ") and "\n" not in short["message"], out
    assert out["largest_setpoint_gap_s"] <= MAX_SETPOINT_GAP_S, out
    assert out["setpoint_rate_hz"] >= 0.85 * out["controller_rate_hz"], out  # a loaded machine skips a few periods
