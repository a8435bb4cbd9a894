"""Identification: bags simulated with known parameters (perturbed 10-30 % from
config/arm.yaml), fitted back by `bha identify` and by the pipeline; the identifiability
verdicts; the fitted config removing the controller's model bias; Dask on loopback.

Small meshes (2 elements per bellows, for the simulated arm and the fit alike) and short
bags keep the module short; the physics is the same at any mesh.
"""
from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from bha_ros.bag import BagWriter
from bha_ros.bag import messages as msgs
from bha_ros.cli import main as bha
from bha_ros.config_file import Section
from bha_ros.control.model_adapter import ArmTipModel
from bha_ros.control.tip_controller import ControllerGains, TipController
from bha_ros.identify.evaluators import DaskEvaluator, SerialEvaluator
from bha_ros.identify.excitation import Excitation, Segment, design_excitation
from bha_ros.identify.parameters import check_names, with_factors
from bha_ros.identify.pipeline import Options, identify
from bha_ros.identify.recording import read_recording
from bha_ros.identify.simulate import valve_responses
from bha_ros.identify.synthetic import simulate_to_bags
from bha_ros.model.build import build_model
from bha_ros.model.full import FullArmModel, params_from_config
from bha_ros.model.valves import ValveModel
from bha_ros.names import BELLOWS_NAMES

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config" / "arm.yaml"
SIM_CONFIG = ROOT / "config" / "simulator.yaml"
ELEMENTS = 2
START_VALVE = (0.05, 1.5e6)          # config/simulator.yaml
TRUE_VALVE = (0.065, 1.5e6)          # time constant +30 %
TRUE_FACTORS = {"bellows_offset": 1.15, "effective_area": 1.2, "damping": 1.25}
FIT = ["bellows_offset", "effective_area", "damping", "valve_time_constant"]
DURATION_S = 48.0


def _start_params():
    root = Section.from_file(CONFIG)
    root.string("model")
    return replace(params_from_config(root), elements_per_bellows=ELEMENTS)


def _truth():
    return with_factors(_start_params(), TRUE_FACTORS)


@pytest.fixture(scope="module")
def bags(tmp_path_factory) -> dict[str, Path]:
    """One simulation, two bags: without noise, and with 1 mm tip and 1 kPa pressure noise."""
    folder = tmp_path_factory.mktemp("identify")
    clean, noisy = simulate_to_bags({folder / "clean": (0.0, 0.0), folder / "noisy": (1e-3, 1e3)}, _truth(),
                                    design_excitation(DURATION_S, 1.2e5, seed=1), valve=TRUE_VALVE, seed=7)
    return {"clean": clean, "noisy": noisy}


@pytest.fixture(scope="module")
def clean_bag(bags) -> Path:
    return bags["clean"]


@pytest.fixture(scope="module")
def clean_fit(clean_bag, tmp_path_factory):
    """`bha identify` as a user runs it, on the noise-free bag."""
    out = tmp_path_factory.mktemp("fit") / "fitted.yaml"
    plots = out.parent / "plots"
    proc = subprocess.run([sys.executable, "-m", "bha_ros", "identify", str(clean_bag), "--config", str(CONFIG),
                           "--fit", *FIT, "--out", str(out), "--elements", str(ELEMENTS), "--workers", "2",
                           "--dynamic-seconds", "8", "--simulator-config", str(SIM_CONFIG),
                           "--plot", str(plots), "--json"],
                          capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout), out, proc.stderr


def _estimates(report: dict) -> dict:
    return {p["name"]: p for s in report["stages"] for p in s["parameters"]}


def test_excitation_design_covers_the_box_in_three_parts():
    ex = design_excitation(120.0, 1.2e5, seed=4)
    assert [s.name for s in ex.segments] == ["staircase", "steps", "multisine"]
    assert ex.duration_s == pytest.approx(120.0)
    assert ex.setpoints_pa.min() >= 0.0 and ex.setpoints_pa.max() <= 1.2e5
    stair = ex.setpoints_pa[ex.times_s < ex.segments[0].end_s]
    # every channel's range is covered (a Latin hypercube: one level in each slice)
    assert np.all(stair.max(axis=0) > 0.85 * 1.2e5) and np.all(stair.min(axis=0) < 0.2 * 1.2e5)
    again = design_excitation(120.0, 1.2e5, seed=4)
    other = design_excitation(120.0, 1.2e5, seed=5)
    assert np.array_equal(ex.setpoints_pa, again.setpoints_pa)
    assert not np.array_equal(ex.setpoints_pa, other.setpoints_pa)
    # the multisine moves every channel, and starts and ends at the centre (no jump)
    multi = ex.setpoints_pa[ex.times_s >= ex.segments[2].start_s]
    assert np.all(np.ptp(multi, axis=0) > 0.3 * 1.2e5)
    assert np.allclose(multi[0], 0.6e5) and np.allclose(multi[-1], 0.6e5, atol=1.0)


@pytest.mark.parametrize("kwargs, message", [
    ({"duration_s": 10.0, "max_pressure_pa": 1e5}, "duration 10 s not allowed"),
    ({"duration_s": 60.0, "max_pressure_pa": 2e5}, "max pressure 200000 Pa not allowed"),
    ({"duration_s": 60.0, "max_pressure_pa": 1e5, "seed": -1}, "seed -1 not allowed"),
])
def test_excitation_rejects_bad_input(kwargs, message):
    with pytest.raises(Exception, match=message):
        design_excitation(**kwargs)


def test_identify_recovers_parameters_within_2_percent_without_noise(clean_fit):
    report, out, stderr = clean_fit
    est = _estimates(report)
    assert report["not_identifiable"] == []
    for name, factor in TRUE_FACTORS.items():
        assert est[name]["factor"] == pytest.approx(factor, rel=0.02), name
    assert est["valve_time_constant"]["value"] == pytest.approx(TRUE_VALVE[0], rel=0.02)
    static = next(s for s in report["stages"] if s["stage"] == "static")
    assert static["rms_after"] < 0.1 * static["rms_before"]
    # progress was shown while it ran
    assert "static: evaluation" in stderr and "dynamic: done" in stderr
    for name in ("static.png", "dynamic.png", "valve.png"):
        assert (out.parent / "plots" / name).stat().st_size > 10_000


def test_fitted_config_loads_with_values_and_provenance(clean_fit, clean_bag):
    report, out, _ = clean_fit
    root = Section.from_file(out)
    assert root.string("model") == "full"
    fitted = params_from_config(root)
    start = _start_params()
    truth = _truth()
    assert fitted.bellows_offset_m[0] == pytest.approx(truth.bellows_offset_m[0], rel=0.02)
    assert fitted.effective_area_m2 == pytest.approx(truth.effective_area_m2, rel=0.02)
    assert fitted.axial_stiffness_n_m == start.axial_stiffness_n_m  # not fitted: unchanged
    text = out.read_text()
    assert f"identified from {clean_bag.resolve()} on " in text
    assert text.count("identified from") == 4  # offset, area, two damping coefficients
    sim = yaml.safe_load(out.with_name("fitted_simulator.yaml").read_text())["/**"]["ros__parameters"]
    assert sim["valve_time_constant"] == pytest.approx(TRUE_VALVE[0], rel=0.02)
    assert sim["model_config"] == str(out.resolve())


def test_noisy_bag_recovers_parameters_within_5_percent(bags):
    rec = read_recording(bags["noisy"])
    result = identify(rec, _start_params(), START_VALVE, check_names(FIT), SerialEvaluator(),
                      Options(dynamic_budget_s=8.0))
    est = {e.name: e for s in result.stages for e in s.estimates}
    for name, factor in TRUE_FACTORS.items():
        assert est[name].identifiable and est[name].factor == pytest.approx(factor, rel=0.05), name
    assert result.valve[0] == pytest.approx(TRUE_VALVE[0], rel=0.05)


def _equal_pressure_staircase() -> Excitation:
    """All six bellows at the same pressure: the arm only stretches, never bends."""
    levels = np.array([0.2, 0.8, 0.5, 1.0, 0.35, 0.65]) * 1.2e5
    per = 200  # 4 s at 50 Hz
    values = np.repeat(levels, per)[:, None] * np.ones(6)
    return Excitation(50.0, np.arange(len(values)) / 50.0, values, (Segment("staircase", 0.0, len(values) / 50.0),))


@pytest.fixture(scope="module")
def stretch_bag(tmp_path_factory) -> Path:
    """The equal-pressure staircase, simulated once, recorded with arm_state (bellows lengths)
    besides the tip pose."""
    bag, = simulate_to_bags({tmp_path_factory.mktemp("stretch") / "stretch_only": (0.0, 0.0)}, _truth(),
                            _equal_pressure_staircase(), valve=TRUE_VALVE, arm_state=True)
    return bag


def test_too_little_excitation_reports_unidentifiable_parameters(stretch_bag, tmp_path):
    bag = stretch_bag
    out = tmp_path / "fitted.yaml"
    proc = subprocess.run([sys.executable, "-m", "bha_ros", "identify", str(bag), "--config", str(CONFIG),
                           "--fit", "bellows_offset", "effective_area", "axial_stiffness", "--out", str(out),
                           "--elements", "2", "--workers", "1", "--simulator-config", str(SIM_CONFIG)],
                          capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = {line.split()[0]: line for line in proc.stdout.splitlines()[1:] if line.startswith("    ")}
    # without bending the offset changes next to nothing (the end effector's centre of mass,
    # 6 mm off the axis, bends the arm by a fraction of a millimetre: it leaves the offset
    # determined only to tens of per cent, or not at all) ...
    offset = lines["bellows_offset"]
    assert "NOT IDENTIFIABLE: the measurements do not change with it" in offset or (
        "NOT IDENTIFIABLE: determined only to" in offset), offset
    # ... and area and stiffness act through their ratio only: one of the two is refused
    refused = [n for n in ("effective_area", "axial_stiffness") if "NOT IDENTIFIABLE" in lines[n]]
    assert len(refused) == 1, proc.stdout
    kept = ({"effective_area", "axial_stiffness"} - set(refused)).pop()
    assert "correlation" in lines[refused[0]] and kept in lines[refused[0]]
    # no number is written for the refused ones: only the kept one carries the provenance
    text = out.read_text()
    assert text.count("identified from") == 1
    assert 'offset: {value: [0.040, 0.040], unit: m, source: "estimate' in text


def _bag_with(path: Path, topics: list[str]) -> Path:
    with BagWriter(path) as bag:
        for k in range(3):
            stamp = 1_000_000_000 * (k + 1)
            for topic in topics:
                msg = msgs.bellows_pressures(BELLOWS_NAMES, np.zeros(6), stamp)
                bag.write(topic, msg.__msgtype__, msgs.serialize(msg), stamp)
    return path


def test_bag_without_needed_topics_gives_one_clear_line(tmp_path):
    bag = _bag_with(tmp_path / "pressures_only", ["/bha/pressure", "/bha/pressure_setpoint"])
    proc = subprocess.run([sys.executable, "-m", "bha_ros", "identify", str(bag), "--config", str(CONFIG),
                           "--fit", "effective_area", "--out", str(tmp_path / "f.yaml"),
                           "--simulator-config", str(SIM_CONFIG)],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("bha: error: bag ") and "lacks /bha/tip_pose" in lines[0]
    assert "--pose-topic" in lines[0] and "/bha/pressure" in lines[0]
    assert not (tmp_path / "f.yaml").exists()


@pytest.mark.parametrize("args, message", [
    (["--fit", "stiffness"], "--fit stiffness: unknown parameter; allowed: bellows_offset"),
    (["--fit", "damping", "damping_mass"], "give it or damping_mass/damping_stiffness, not both"),
    (["--fit", "damping", "--workers", "2", "--dask", "tcp://127.0.0.1:1"], "give --workers or --dask, not both"),
    (["--fit", "damping", "--noise-mm", "0"], "--noise-mm 0.0 not allowed"),
])
def test_bad_options_give_one_line(tmp_path, capsys, args, message):
    bag = _bag_with(tmp_path / "bag", ["/bha/pressure"])
    code = bha(["identify", str(bag), "--config", str(CONFIG), "--out", str(tmp_path / "f.yaml"),
                "--simulator-config", str(SIM_CONFIG), *args])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert message in err


def _feedforward_errors(model_params, plant_params, targets) -> np.ndarray:
    """Tip error of the plant under the controller's feedforward (inverse statics on its
    own model), m: the bias the integral action would otherwise have to remove."""
    plant = FullArmModel(plant_params)
    ctrl = TipController(ArmTipModel(FullArmModel(model_params)), 6, ControllerGains())
    return np.array([np.linalg.norm(plant.static(ctrl.inverse_statics(t).pressures_pa).tip_position_m - t)
                     for t in targets])


def test_fitted_config_removes_the_controller_bias(clean_fit):
    _, out, _ = clean_fit
    truth = _truth()
    plant = FullArmModel(truth)
    targets = [plant.static(np.array(p) * 1e5).tip_position_m.copy()
               for p in ([0.2, 0.6, 0.6, 0.3, 0.5, 0.5], [0.7, 0.2, 0.5, 0.6, 0.3, 0.4],
                         [0.4, 0.5, 0.1, 0.2, 0.6, 0.3])]
    fitted = build_model(out, elements_per_bellows=ELEMENTS).params  # as the controller node builds it
    wrong = _feedforward_errors(_start_params(), truth, targets)
    right = _feedforward_errors(fitted, truth, targets)
    assert np.all(wrong > 5e-3), wrong      # the config's estimates miss by 11 to 14 mm
    assert np.all(right < 1e-3), right      # the fitted model by less than a millimetre


@pytest.fixture(scope="module")
def loopback_cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        yield cluster


def test_dask_cluster_gives_the_same_fit_as_local_processes(clean_bag, loopback_cluster, tmp_path):
    assert loopback_cluster.scheduler_address.startswith("tcp://127.0.0.1:")
    rec = read_recording(clean_bag)
    fits = check_names(["effective_area"])
    evaluator = DaskEvaluator(loopback_cluster.scheduler_address)
    try:
        remote = identify(rec, _start_params(), START_VALVE, fits, evaluator)
    finally:
        evaluator.close()
    local = identify(rec, _start_params(), START_VALVE, fits, SerialEvaluator())
    assert remote.stages[0].factors() == local.stages[0].factors()
    # and from the command line, as a user on a cluster would
    out = tmp_path / "fitted.yaml"
    proc = subprocess.run([sys.executable, "-m", "bha_ros", "identify", str(clean_bag), "--config", str(CONFIG),
                           "--fit", "effective_area", "--out", str(out), "--elements", "2",
                           "--dask", loopback_cluster.scheduler_address, "--simulator-config", str(SIM_CONFIG),
                           "--json"], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Dask cluster at tcp://127.0.0.1:" in proc.stderr
    report = json.loads(proc.stdout)
    assert {k: v["factor"] for k, v in _estimates(report).items()} == local.stages[0].factors()


@pytest.mark.parametrize("args, message", [
    (["--max-bar", "2"], "--max-bar 2.0 not allowed: must be in (0, 1.5] bar"),
    (["--duration", "5"], "excitation duration 5 s not allowed: must be within 30..7200 s"),
    (["--config", str(ROOT / "config" / "paper.yaml")], "drives the full model's six bellows"),
    (["--out", "."], "exists already; a bag is never overwritten"),
])
def test_excite_refuses_bad_input_before_starting_anything(capsys, args, message):
    base = {"--config": str(CONFIG), "--out": "/tmp/never-written-bag"}
    for i in range(0, len(args), 2):
        base[args[i]] = args[i + 1]
    code = bha(["excite", *[v for kv in base.items() for v in kv]])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert message in err
    assert not Path("/tmp/never-written-bag").exists()


def test_bellows_lengths_of_arm_state_fit_as_well_as_the_tip(stretch_bag):
    bag = stretch_bag
    rec = read_recording(bag, measure="lengths")
    assert rec.measured.values.shape[1] == 6
    result = identify(rec, _start_params(), START_VALVE, check_names(["effective_area"]), SerialEvaluator())
    assert result.stages[0].factors()["effective_area"] == pytest.approx(1.2, rel=0.02)


def test_valve_responses_of_many_valves_at_once_are_the_valve_model_per_valve():
    rng = np.random.default_rng(3)
    commands = np.clip(np.cumsum(rng.normal(0.0, 2e4, (300, 6)), axis=0), 0.0, 1.5e5)
    start = np.full(6, 2e4)
    valves = [(0.05, 1.5e6), (0.0, 1.5e6), (0.08, 0.0), (0.0, 0.0), (0.02, 3e5)]
    batch = valve_responses(valves, commands, 0.01, start)
    for valve, prediction in zip(valves, batch):
        model = ValveModel(6, *valve)
        model.reset(start)
        assert np.array_equal(prediction.valve_pressures(), np.array([model.step(c, 0.01) for c in commands]))


def test_dead_time_search_finds_a_fractional_delay_and_leaves_the_time_constant_alone():
    """A valve (tau 50 ms) behind a transport delay of 2.4 samples of 10 ms, simulated exactly
    on a 1 ms grid: the search finds the delay to its resolution, and the time constant fitted
    with that delay stays within 2 % (a whole-sample search put the 0.4 sample into tau)."""
    from bha_ros.identify.segments import DEAD_TIME_RESOLUTION_STEPS, dead_time_steps, delayed

    rng = np.random.default_rng(4)
    dt, fine, delay_s, tau = 0.01, 10, 0.024, 0.05
    held = np.repeat(rng.uniform(0.0, 1.0e5, (60, 6)), 25, axis=0)  # 0.25 s holds, (1500, 6)
    u_fine = np.repeat(held, fine, axis=0)
    shift = int(round(delay_s / dt * fine))
    u_fine = np.vstack([np.repeat(u_fine[:1], shift, axis=0), u_fine[:-shift]])
    p, out = np.zeros(6), []
    for k, u in enumerate(u_fine):
        p = p + (u - p) * (1.0 - np.exp(-dt / fine / tau))
        if k % fine == fine - 1:
            out.append(p.copy())
    measured = np.array(out)[1:]
    commands = held[1:]
    steps = dead_time_steps(commands, measured, np.zeros(6), dt, (tau, 0.0))
    assert abs(steps - delay_s / dt) <= DEAD_TIME_RESOLUTION_STEPS
    taus = tau * np.linspace(0.9, 1.1, 41)
    model = ValveModel(6, tau, 0.0)

    def error(t: float, d: float) -> float:
        model.time_constant_s = t
        model.reset(np.zeros(6))
        return float(sum(np.sum((model.step(c, dt) - m) ** 2) for c, m in zip(delayed(commands, d), measured)))

    assert min(taus, key=lambda t: error(t, steps)) == pytest.approx(tau, rel=0.02)
    assert delayed(commands, 1.5) == pytest.approx(0.5 * delayed(commands, 1) + 0.5 * delayed(commands, 2))
    with pytest.raises(ValueError, match="must be >= 0"):
        delayed(commands, -1)
