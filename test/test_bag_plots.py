"""`bha plot` on bags with known content: a damped free vibration of known period, and a
tip held at a known distance from stepped targets."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread
from scipy.optimize import brentq

import bha_ros.cli
from bha_ros.analysis.bag_metrics import tip_period
from bha_ros.analysis.bag_report import plot_bag
from bha_ros.analysis.bag_series import TopicSeries, time_axis
from bha_ros.bag import BagReader, BagWriter
from bha_ros.bag import messages as msgs
from bha_ros.bag.typestore import default_typestore
from bha_ros.names import BELLOWS_NAMES
from bha_ros.snapshot import ArmSnapshot

REPO = Path(__file__).resolve().parents[1]
RATE_HZ = 100
DURATION_S = 10.0
PERIOD_S = 0.62  # damped period of the synthetic free vibration
ZETA = 0.03
AMPLITUDE_M = 0.02
WALL_T0_NS = 1_700_000_000_000_000_000
SIM_T0_NS = 3_000_000_000  # the simulator's clock starts at 3 s
SLOWDOWN = 2.0  # the "simulator" runs at half real time: receive times are stretched


def tip_x(t: float) -> float:
    omega_d = 2 * math.pi / PERIOD_S
    omega_n = omega_d / math.sqrt(1 - ZETA**2)
    return AMPLITUDE_M * math.exp(-ZETA * omega_n * t) * math.cos(omega_d * t)


def snapshot(t: float) -> ArmSnapshot:
    x = tip_x(t)
    # Two straight bellows per side bending with the tip: nodes along z, offset in x.
    s = np.linspace(0.0, 1.0, 5)[:, None]
    bones = [np.hstack([x * s**2 + 0.02 * (b % 3 - 1), 0.0 * s, 0.25 * s + 0.25 * (b // 3)]) for b in range(6)]
    plates = np.array([[x / 4, 0.0, 0.25, 0, 0, 0, 1], [x, 0.0, 0.5, 0, 0, 0, 1]], dtype=float)
    return ArmSnapshot(time_s=t, pressures_pa=np.full(6, 50_000.0), node_positions_m=bones,
                       bellows_lengths_m=np.full(6, 0.25), plate_poses=plates)


@pytest.fixture
def bha(capsys):
    def run(*argv):
        status = bha_ros.cli.main([str(a) for a in argv])
        out = capsys.readouterr()
        return status, out.out, out.err

    return run


@pytest.fixture(scope="module")
def free_vibration_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("plots") / "free"
    n = int(DURATION_S * RATE_HZ)
    with BagWriter(path) as bag:
        for i in range(n):
            t = i / RATE_HZ
            sim_ns = SIM_T0_NS + i * 10_000_000
            wall_ns = WALL_T0_NS + int(SLOWDOWN * i * 10_000_000)
            snap = snapshot(t)
            state = msgs.arm_state(snap, BELLOWS_NAMES, sim_ns)
            bag.write("/arm7/arm_state", msgs.ARM_STATE, msgs.serialize(state), wall_ns)
            bag.write("/arm7/pressure", msgs.BELLOWS_PRESSURES,
                      msgs.serialize(msgs.bellows_pressures(BELLOWS_NAMES, snap.pressures_pa, sim_ns)), wall_ns + 1)
            if i % 10 == 0:
                bag.write("/arm7/pressure_setpoint", msgs.BELLOWS_PRESSURES,
                          msgs.serialize(msgs.bellows_pressures(["s1_b1", "s2_b3"], [50_000.0, 60_000.0], sim_ns)),
                          wall_ns + 2)
    return path, n


def test_plot_free_vibration_period_and_files(free_vibration_bag, bha, tmp_path):
    path, n = free_vibration_bag
    status, out, err = bha("plot", path, "--out", tmp_path / "out")
    assert status == 0, err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    # Header stamps (simulated time) are used, so the period is the model's, not 2x it.
    assert summary["time_source"] == "header.stamp"
    assert summary["dominant_period_axis"] == "x"
    assert summary["dominant_period_s"] == pytest.approx(PERIOD_S, rel=0.02)
    assert summary["message_counts"] == {"/arm7/arm_state": n, "/arm7/pressure": n, "/arm7/pressure_setpoint": n // 10}
    assert summary["duration_s"] == pytest.approx(SLOWDOWN * (n - 1) / RATE_HZ, abs=1e-8)
    assert not any(k.startswith("tracking") for k in summary)
    assert not (tmp_path / "out" / "tracking.png").exists()
    assert "tracking" not in err  # no note about tracking: it is only drawn when targets exist
    for name in ("tip_response.png", "backbone.png", "pressures.png"):
        image = imread(tmp_path / "out" / name)
        assert image.shape[0] > 200 and image.shape[1] > 200
        assert np.ptp(image[..., :3]) > 0.5, f"{name} is blank"
        assert str(tmp_path / "out" / name) in out


def test_plot_reads_the_bag_recovered(free_vibration_bag, tmp_path):
    """The same period from the MCAP alone (metadata ignored), via the library call."""
    path, _ = free_vibration_bag
    with BagReader(path, recover=True) as bag:
        written, notes = plot_bag(bag, tmp_path / "rec")
    assert notes == []
    assert {p.name for p in written} == {"tip_response.png", "backbone.png", "pressures.png", "summary.json"}
    summary = json.loads((tmp_path / "rec" / "summary.json").read_text())
    assert summary["dominant_period_s"] == pytest.approx(PERIOD_S, rel=0.02)


def test_step_targets_held_3_mm_off(tmp_path, bha):
    """Tip 3 mm beside each held target: each target's settled error is 3 mm, it never
    comes within 2 mm; the 5 tip samples before the first target belong to no target, and
    a controlled run has no dominant period."""
    offset = np.array([0.0, 0.003, 0.0])
    path = tmp_path / "track"
    with BagWriter(path) as bag:
        for i in range(600):
            stamp = SIM_T0_NS + i * 10_000_000
            target = np.array([0.01 * (1 + max(i - 5, 0) // 200), 0.0, 0.5])
            if i % 200 == 5:
                point = msgs.point_stamped(target, stamp)
                bag.write("/bha/tip_target", msgs.POINT_STAMPED, msgs.serialize(point), stamp)
            bag.write("/bha/tip_pose", msgs.POSE_STAMPED,
                      msgs.serialize(msgs.pose_stamped([*(target + offset), 0, 0, 0, 1], stamp)), stamp + 1)
    status, _, err = bha("plot", path, "--out", tmp_path / "out")
    assert status == 0
    assert "backbone.png not drawn" in err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert [t["at_s"] for t in summary["targets"]] == [0.05, 2.05, 4.05]
    assert [t["hold_s"] for t in summary["targets"]] == [2.0, 2.0, 1.94]  # the last ends with the record
    for row in summary["targets"]:
        assert row["settled_error_mm"] == 3.0 and row["time_to_2mm_s"] is None and row["overshoot_mm"] == 0.0
    assert summary["dominant_period_s"] is None
    assert "not a free vibration (step targets)" in summary["dominant_period_note"]
    assert imread(tmp_path / "out" / "tracking.png").shape[0] > 200


def _wrench(force_n, stamp_ns):
    t = default_typestore().types
    vector3 = t["geometry_msgs/msg/Vector3"]
    wrench = t["geometry_msgs/msg/Wrench"](force=vector3(x=force_n[0], y=force_n[1], z=force_n[2]),
                                           torque=vector3(x=0.0, y=0.0, z=0.0))
    return t["geometry_msgs/msg/WrenchStamped"](header=msgs.header(stamp_ns), wrench=wrench)


def test_step_target_and_push_figures_from_a_bag(tmp_path, bha):
    """A first-order approach to one target (50 mm step, tau 0.3 s) for 3 s, then a push at
    3 s that moves the tip P (t/tau) e^(1 - t/tau) sideways (P = 8 mm, tau = 0.25 s) for 3 s:
    the summary holds the analytic figures at the bag's 100 Hz resolution."""
    target = np.array([0.10, 0.0, 0.30])
    path = tmp_path / "push"
    with BagWriter(path) as bag:
        for i in range(600):
            t, stamp = i / RATE_HZ, SIM_T0_NS + i * 10_000_000
            tip = target.copy()
            if t < 3.0:
                tip[0] -= 0.05 * math.exp(-t / 0.3)
            else:
                s = t - 3.0
                tip[1] += 0.008 * (s / 0.25) * math.exp(1 - s / 0.25)
            if i == 0:
                bag.write("/bha/tip_target", msgs.POINT_STAMPED, msgs.serialize(msgs.point_stamped(target, stamp)),
                          stamp)
            if i == 300:
                bag.write("/bha/tip_wrench", "geometry_msgs/msg/WrenchStamped",
                          msgs.serialize(_wrench([0.0, 1.0, 0.0], stamp)), stamp)
            bag.write("/bha/tip_pose", msgs.POSE_STAMPED, msgs.serialize(msgs.pose_stamped([*tip, 0, 0, 0, 1], stamp)),
                      stamp + 1)
    status, _, err = bha("plot", path, "--out", tmp_path / "out")
    assert status == 0, err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    (step,) = summary["targets"]
    assert step["at_s"] == 0.0 and step["hold_s"] == 3.0 and step["step_mm"] == 50.0
    assert step["time_to_2mm_s"] == pytest.approx(0.3 * math.log(50 / 2), abs=0.01)
    assert step["settled_error_mm"] == pytest.approx(50 * math.exp(-2.99 / 0.3), abs=0.005)
    assert step["overshoot_mm"] == 0.0 and step["path_deviation_mm"] == 0.0  # straight along x
    (push,) = summary["tip_loads"]
    assert push["at_s"] == 3.0 and push["force_n"] == [0.0, 1.0, 0.0]
    assert push["peak_deviation_mm"] == pytest.approx(8.0, abs=0.01)
    recovery = brentq(lambda s: 0.008 * (s / 0.25) * math.exp(1 - s / 0.25) - 0.002, 0.25, 3.0)
    assert push["recovery_to_2mm_s"] == pytest.approx(recovery, abs=0.01)
    assert "tip load changes" in summary["dominant_period_note"]


def test_plot_errors(tmp_path, bha):
    path = tmp_path / "other"
    with BagWriter(path) as bag:
        text = default_typestore().types["std_msgs/msg/String"](data="hi")
        bag.write("/chatter", "std_msgs/msg/String", msgs.serialize(text), 1)
    status, _, err = bha("plot", path, "--out", tmp_path / "out")
    assert status == 2 and "has none of the bha topics" in err and "/chatter (std_msgs/msg/String)" in err


def test_paper_model_free_vibration_period_is_one_over_f1(tmp_path, bha):
    """The seed paper's model (Table 1 pressures and plate forces, released at rest) run for
    10 s and recorded at 100 Hz: the bag's tip period equals 1/f1 of its modal analysis."""
    from bha_ros.model.build import build_model

    model = build_model(REPO / "config" / "paper.yaml")
    f1_hz = float(model.modes(1)[0])
    model.reset()
    pressures = model.snapshot().pressures_pa
    every = round(1.0 / (RATE_HZ * model.dt_s))
    path = tmp_path / "paper"
    with BagWriter(path) as bag:
        for step in range(1, round(DURATION_S / model.dt_s) + 1):
            snap = model.step(pressures)
            if step % every:
                continue
            stamp = round(snap.time_s * 1e9)
            bag.write("/bha/arm_state", msgs.ARM_STATE,
                      msgs.serialize(msgs.arm_state(snap, model.bellows_names, stamp)), WALL_T0_NS + stamp)
    status, _, err = bha("plot", path, "--out", tmp_path / "out")
    assert status == 0, err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["dominant_period_s"] == pytest.approx(1.0 / f1_hz, rel=0.02)


def series(topic, header_ns, log_ns):
    return TopicSeries(topic, list(header_ns), list(log_ns), [None] * len(header_ns))


def test_time_axis_takes_header_stamps_only_as_one_clock():
    wall = WALL_T0_NS
    # Simulated time at half speed, paused at 0 for three samples; an unstamped set-point.
    sim_tip = series("/tip", [0, 0, 0] + [10_000_000 * k for k in range(1, 101)],
                     [wall + 20_000_000 * k for k in range(103)])
    unstamped = series("/setpoint", [0], [wall + 5])
    (tip_t, set_t), source = time_axis([sim_tip, unstamped])
    assert source == "header.stamp"
    assert tip_t[-1] == pytest.approx(1.0) and set_t[0] == 0.0
    # A target stamped with wall time next to simulated time: two clocks -> receive time.
    wall_target = series("/target", [wall + 7], [wall + 7])
    (tip_t, target_t), source = time_axis([sim_tip, wall_target])
    assert source == "receive time"
    assert tip_t[-1] == pytest.approx(102 * 0.02) and target_t[0] == pytest.approx(7e-9)
    # No stamps at all (all zero) -> receive time; stamps going back -> receive time.
    assert time_axis([series("/a", [0, 0], [wall, wall + 10])])[1] == "receive time"
    assert time_axis([series("/a", [5, 3], [wall, wall + 10])])[1] == "receive time"


def test_tip_period_counts_repeated_stamps_once():
    t = np.concatenate([np.zeros(30), np.arange(1, 1001) * 0.01])
    x = np.where(t > 0, np.sin(2 * np.pi * t / PERIOD_S), 0.0)
    tip = np.column_stack([0.001 * x, 0.01 * x, np.full_like(t, 0.5)])
    period, axis, why = tip_period(t, tip)
    assert (axis, why) == ("y", "")
    assert period == pytest.approx(PERIOD_S, rel=1e-3)
