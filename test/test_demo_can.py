"""The main job's scenario (b) on the CAN backend, as a user runs it (`bha demo --backend can
--only full`: the virtual arm on a loopback CAN bus, its independent watchdog, the gateway
over CAN, the estimator and the controller), and its figures checked against the bag they
come from, read here with the MCAP reference reader (mcap, mcap-ros2-support) and computed
here again: each target's error at the end of its own hold, time to 2 mm, overshoot and
distance from the straight line, the push's and its release's deviations, each over its
own window, no phase stretched into the shutdown's vent."""
# (The live figures the demo prints are taken at another instant and are not compared: the
# summary says how they differ.)
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from ros_harness import node_env

pytestmark = pytest.mark.ros


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _read(bag, topic: str, value) -> tuple[np.ndarray, np.ndarray]:
    rows = []
    for path in sorted(bag.glob("*.mcap")):
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            rows += [(_stamp(m.decoded_message), value(m.decoded_message))
                     for m in reader.iter_decoded_messages(topics=[topic])]
    rows.sort(key=lambda row: row[0])
    return np.array([t for t, _ in rows]), np.array([v for _, v in rows])


def _time_within(t: np.ndarray, error_mm: np.ndarray, start_s: float) -> float | None:
    """Time from `start_s` after which `error_mm` stays within 2 mm (rounded as the summary);
    None if the last sample is outside."""
    outside = np.flatnonzero(error_mm > 2.0)
    if len(outside) == 0:
        return 0.0
    return None if outside[-1] == len(t) - 1 else round(float(t[outside[-1] + 1] - start_s), 3)


def _step_figures(t: np.ndarray, tip: np.ndarray, target: np.ndarray, start_s: float) -> dict:
    """One target's figures over its hold, computed here from the bag's samples: step,
    error at the end, time to 2 mm, overshoot past the target along the travel, largest
    distance from the straight segment tip-at-the-step -> target (mm, s)."""
    travel = target - tip[0]
    step = float(np.linalg.norm(travel))
    direction = travel / step
    along = np.clip((tip - tip[0]) @ direction, 0.0, step)
    error_mm = np.linalg.norm(tip - target, axis=1) * 1e3
    return {"step_mm": step * 1e3, "settled_error_mm": error_mm[-1],
            "time_to_2mm_s": _time_within(t, error_mm, start_s),
            "overshoot_mm": max(0.0, float(((tip - target) @ direction).max())) * 1e3,
            "path_deviation_mm": float(np.linalg.norm(tip - tip[0] - np.outer(along, direction), axis=1).max()) * 1e3}


def test_can_demo_figures_are_the_bags_own(ros_domain_id, tmp_path):
    out = tmp_path / "demo"
    run = subprocess.run([sys.executable, "-m", "bha_ros", "demo", "--backend", "can", "--only", "full",
                          "--out", str(out)], env=node_env(ros_domain_id), capture_output=True, text=True,
                         timeout=900)
    assert run.returncode == 0, run.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())["full"]
    assert summary["backend"] == "can"
    bag = out / "full" / "bag"
    tip_t, tip = _read(bag, "/demo/arm_state", lambda m: [m.tip_pose.position.x, m.tip_pose.position.y,
                                                          m.tip_pose.position.z])
    target_t, targets = _read(bag, "/demo/tip_target", lambda m: [m.point.x, m.point.y, m.point.z])
    wrench_t, _ = _read(bag, "/demo/tip_wrench", lambda m: m.wrench.force.x)
    # The targets in the order sent (the latched topic may repeat one), then the push and
    # its release: each phase ends where the next begins, the last where the bag ends.
    first = np.r_[True, np.any(np.diff(targets, axis=0) != 0, axis=1)]
    starts = list(target_t[first]) + list(wrench_t)
    ends = starts[1:] + [tip_t[-1] + 1e-9]
    rows = summary["targets"]
    assert len(rows) == int(first.sum()) == 4
    for i, row in enumerate(rows):
        in_hold = (tip_t >= starts[i]) & (tip_t < ends[i])
        figures = _step_figures(tip_t[in_hold], tip[in_hold], targets[first][i], starts[i])
        for key, value in figures.items():
            if value is None:  # never within 2 mm
                assert row[key] is None, (i, key)
            else:
                assert row[key] == pytest.approx(value, abs=0.0006 if key.endswith("_s") else 0.006), (i, key)
        assert row["hold_s"] == pytest.approx(3.0, abs=0.1)  # its own hold, nothing after it
    # The push and its release, each over its own window, against the last target.
    for j, row in enumerate(summary["tip_loads"]):
        window = (tip_t >= starts[4 + j]) & (tip_t < ends[4 + j])
        deviation_mm = np.linalg.norm(tip[window] - targets[-1], axis=1) * 1e3
        assert row["peak_deviation_mm"] == pytest.approx(deviation_mm.max(), abs=0.006), j
        assert row["final_deviation_mm"] == pytest.approx(deviation_mm[-1], abs=0.006), j
        assert row["recovery_to_2mm_s"] == _time_within(tip_t[window], deviation_mm, starts[4 + j]), j
    # The last phase (the push released) ends with the scenario: no vent in the bag, the tip
    # still at the last target (the shutdown's vent would drop it by about 40 mm).
    released = summary["tip_loads"][-1]
    assert released["final_deviation_mm"] == pytest.approx(np.linalg.norm(tip[-1] - targets[-1]) * 1e3, abs=0.006)
    # (The recorder takes what arrives until it has stopped: the last phase runs up to about a
    # second past its 3 s hold, never into the vent, which comes after the recorder stopped.)
    assert released["final_deviation_mm"] < 5.0 and tip_t[-1] - starts[-1] < 3.0 + 1.5
    # What the demo printed live is labelled as such, and the summary says how it differs.
    assert "live" in summary["settled_errors_note"] and len(summary["settled_errors_mm"]["targets"]) == 4
    assert "(live)" in run.stderr
