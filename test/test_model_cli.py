"""`bha modes | static | simulate` in-process and as `python -m bha_ros`, including bad input."""
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from bha_ros.analysis.plots import plot_backbones
from bha_ros.cli import main
from bha_ros.model.build import build_model
from bha_ros.names import BELLOWS_NAMES

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config" / "paper.yaml"


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys, *argv):
    code, out, err = run(capsys, *argv, "--json")
    assert code == 0, err
    return json.loads(out)


def test_modes_json_at_zero_pressure_is_the_equivalent_cantilever(capsys):
    data = run_json(capsys, "modes", "--config", CONFIG, "--count", 3, "--pressure-pa", 0,
                    "--flow-velocity", 0, "--mass", "consistent")
    # 3 EI, 3 m, length 2 L of Table 1 (I = pi R^3 t); beta_1 L = 1.8751041.
    ei, mu, length = 3 * 155000.0 * math.pi * 0.0341**3 * 0.0007, 3 * 1.643, 2 * 0.1014
    f1 = 1.8751041**2 / (2 * math.pi) * math.sqrt(ei / (mu * length**4))
    assert data["model"] == "paper"
    assert len(data["frequencies_hz"]) == 3
    assert data["frequencies_hz"][0] == pytest.approx(f1, rel=5e-4)
    assert data["pressures_pa"] == [0.0] * 6


def test_modes_text_and_element_override(capsys):
    code, out, _ = run(capsys, "modes", "--config", CONFIG, "--elements", 4, "--count", 2)
    assert code == 0
    assert out.count("Hz") == 2


def test_static_json_has_tip_and_every_bellows(capsys):
    data = run_json(capsys, "static", "--config", CONFIG, "--no-gravity")
    assert len(data["tip"]) == 3 and len(data["tip_quaternion"]) == 4
    assert data["tip"][1] == 0.0 and data["tip"][2] == pytest.approx(2 * 0.1014)
    assert set(data["bellows"]) == set(BELLOWS_NAMES)
    for nodes in data["bellows"].values():
        assert np.asarray(nodes).shape == (10, 3)
    assert data["bellows"]["s2_b1"][-1] == data["tip"]


def test_static_tip_force_unpressurised_is_the_cantilever_deflection(capsys, tmp_path):
    """No pressure and no flow: the bundle is the equivalent cantilever (3 EI, length 2 L of
    Table 1), whose tip moves F (2L)^3 / (3 * 3 EI) under a tip force F; the Hermite beam
    elements are exact for a tip load, so only rounding remains. The configured plate
    forces act in both solves and cancel in the difference (the model is linear)."""
    config = yaml.safe_load(CONFIG.read_text())
    config["flow_velocities"]["value"] = [0.0] * 6
    still = tmp_path / "no_flow.yaml"
    still.write_text(yaml.safe_dump(config))
    zero = ["--pressures-bar", *[0] * 6]
    base = np.array(run_json(capsys, "static", "--config", still, *zero)["tip"])
    pushed = np.array(run_json(capsys, "static", "--config", still, *zero, "--tip-force", 0.5, 0, 0)["tip"])
    ei, length = 3 * 155000.0 * math.pi * 0.0341**3 * 0.0007, 2 * 0.1014
    assert pushed[0] - base[0] == pytest.approx(0.5 * length**3 / (3 * ei), rel=1e-6)
    assert pushed[1:] == pytest.approx(base[1:], abs=1e-12)


def test_static_tip_force_at_the_configured_pressures_is_the_api_solve(capsys):
    """`--tip-force` reaches the model as the tip wrench (plate 2, x, N): the CLI's tip is
    the static solve of the API with the same force, at the configured pressures."""
    model = build_model(CONFIG)
    pressures = model.reset().pressures_pa
    expected = model.static(pressures, np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0])).tip_position_m
    pushed = run_json(capsys, "static", "--config", CONFIG, "--tip-force", 0.5, 0, 0)["tip"]
    assert pushed == pytest.approx(expected.tolist(), abs=1e-12)


def test_simulate_writes_csv_plots_and_period(capsys, tmp_path):
    f1 = run_json(capsys, "modes", "--config", CONFIG, "--count", 1)["frequencies_hz"][0]
    data = run_json(capsys, "simulate", "--config", CONFIG, "--duration", 1.0, "--out", tmp_path)
    assert data["steps"] == 1000 and data["dt_s"] == 1e-3
    assert data["dominant_period_s"] == pytest.approx(1.0 / f1, rel=0.01)
    csv_lines = (tmp_path / "tip_response.csv").read_text().splitlines()
    assert csv_lines[0] == "time_s,tip_x_m,tip_y_m,tip_z_m"
    assert len(csv_lines) == 1 + 1001
    for name in ("tip_response.png", "backbone.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_simulate_progress_goes_to_stderr_and_stdout_is_only_json(capsys, tmp_path, monkeypatch):
    import bha_ros.subcommands.model as model_cli

    monkeypatch.setattr(model_cli, "_PROGRESS_MIN_STEPS", 10)
    code, out, err = run(capsys, "simulate", "--config", CONFIG, "--duration", 0.05, "--out", tmp_path, "--json")
    assert code == 0
    assert json.loads(out)["steps"] == 50
    assert err.count("bha simulate:") == 10 and "100 %" in err


def test_simulate_dt_override(capsys, tmp_path):
    data = run_json(capsys, "simulate", "--config", CONFIG, "--duration", 0.1, "--dt", 0.002, "--out", tmp_path)
    assert data["steps"] == 50 and data["dt_s"] == 0.002


def test_help_is_available():
    for argv in (["--help"], ["modes", "--help"], ["static", "--help"], ["simulate", "--help"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 0


def test_python_dash_m_runs_the_command():
    proc = subprocess.run([sys.executable, "-m", "bha_ros", "modes", "--config", str(CONFIG), "--json"],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert len(json.loads(proc.stdout)["frequencies_hz"]) == 6


def test_python_dash_m_error_is_one_line(tmp_path):
    missing = tmp_path / "nope.yaml"
    proc = subprocess.run([sys.executable, "-m", "bha_ros", "static", "--config", str(missing)],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"bha: error: {missing}: no such file"


# ---- bad config files ---------------------------------------------------------------------
TEXT = CONFIG.read_text()


def edited(old, new):
    assert old in TEXT
    return TEXT.replace(old, new)


BAD_CONFIGS = {
    "yaml error": (edited("model: paper", "model: [paper"), None, "invalid YAML"),
    "missing key": (edited("  mass_per_length:", "  # mass_per_length:"), "bellows.mass_per_length", "missing key"),
    "misspelled key": (edited("mass_matrix:", "mass_matrx:"), "mesh.mass_matrix", "missing key"),
    "unknown key": (edited("mesh:\n", "mesh:\n  colour: blue\n"), "mesh.colour", "unknown key"),
    "wrong type": (edited("{value: 0.1014,", "{value: long,"), "bellows.length.value", "must be a number"),
    "wrong unit": (edited("{value: 0.1014, unit: m,", "{value: 0.1014, unit: mm,"), "bellows.length.unit", "'m'"),
    "negative length": (edited("{value: 0.1014,", "{value: -0.1014,"), "bellows.length.value", "must be > 0"),
    "zero E": (edited("{value: 155000.0,", "{value: 0,"), "bellows.youngs_modulus.value", "must be > 0"),
    "NaN": (edited("{value: 1.643,", "{value: .nan,"), "bellows.mass_per_length.value", "finite"),
    "bad model": (edited("model: paper", "model: papier"), "model", "allowed: paper, full"),
    "zero elements": (edited("elements_per_bellows: 9", "elements_per_bellows: 0"), "mesh.elements_per_bellows",
                      ">= 1"),
}


@pytest.mark.parametrize("case", sorted(BAD_CONFIGS))
@pytest.mark.parametrize("command", ["modes", "static"])
def test_bad_config_is_one_line_naming_file_and_key(capsys, tmp_path, case, command):
    text, key, reason = BAD_CONFIGS[case]
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    code, out, err = run(capsys, command, "--config", path)
    assert code == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert lines[0].startswith(f"bha: error: {path}")
    if key:
        assert f": {key}:" in lines[0]
    assert reason in lines[0]


def test_missing_file_is_one_line(capsys, tmp_path):
    code, _, err = run(capsys, "simulate", "--config", tmp_path / "none.yaml", "--duration", 1)
    assert code == 2
    assert err.strip() == f"bha: error: {tmp_path / 'none.yaml'}: no such file"


@pytest.mark.parametrize("argv, reason", [
    (["modes", "--count", "0"], "--count"),
    (["modes", "--count", "500"], "mode count"),
    (["modes", "--elements", "0"], "elements per bellows"),
    (["modes", "--pressure-pa", "nan"], "pressure"),
    (["modes", "--flow-velocity", "-1"], "flow velocity"),
    (["modes", "--flow-velocity", "100"], "unstable"),
    (["static", "--tip-force", "0", "1", "0"], "Fy"),
    (["static", "--pressures-bar", "1", "1", "1", "1", "1", "inf"], "--pressures-bar"),
    (["simulate", "--duration", "0"], "--duration"),
    (["simulate", "--duration", "1", "--dt", "-0.001"], "--dt"),
])
def test_bad_options_are_one_line(capsys, argv, reason):
    code, _, err = run(capsys, argv[0], "--config", CONFIG, *argv[1:])
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bha: error:") and reason in lines[0]


# ---- plots (bha_ros/analysis/plots.py), also used by the bag tools --------------------------
def test_plots_draw_planar_and_3d_data_without_pyplot(tmp_path):
    # In a fresh interpreter: the plotting module must not pull in pyplot (global state).
    script = f"""
import json
import sys
import numpy as np
from bha_ros.analysis.plots import plot_backbones, plot_tip_response
from matplotlib.image import imread
t = np.linspace(0, 1, 200)
tip = np.column_stack([0.01 * np.sin(6 * t), 0.004 * np.cos(6 * t), np.full_like(t, 0.2)])
bone = lambda s: np.column_stack([s * np.linspace(0, 0.01, 5), s * np.linspace(0, 0.002, 5), np.linspace(0, 0.1, 5)])
frames = [(k * 0.1, [bone(k), bone(-k)]) for k in range(3)]
planar = [(0.0, [bone(1.0) * np.array([1, 0, 1])])]
shapes = []
for path in (plot_tip_response(t, tip, r"{tmp_path}/tip.png", "tip", "p = 1 bar"),
             plot_backbones(frames, r"{tmp_path}/bones3d.png", "3-D"),
             plot_backbones(planar, r"{tmp_path}/bones2d.png", "planar")):
    shapes.append(imread(path).shape)
assert "matplotlib.pyplot" not in sys.modules
print(json.dumps(shapes))
"""
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    shapes = json.loads(proc.stdout)
    assert all(len(s) == 3 and s[0] > 100 for s in shapes)
    # The 3-D frames get a y-z panel beside the x-z one: a wider figure.
    assert shapes[1][1] > shapes[2][1]


def test_plot_backbones_needs_frames(tmp_path):
    with pytest.raises(ValueError, match="at least one frame"):
        plot_backbones([], tmp_path / "x.png", "empty")


# ---- loads and states the models refuse ---------------------------------------------------
def _bha(*argv: str) -> subprocess.CompletedProcess:
    """`bha ...` in a shell that sourced scripts/env.sh (as `python -m bha_ros`: this
    checkout's env.sh does not put the console script on PATH)."""
    command = ". scripts/env.sh >/dev/null && python -m bha_ros " + " ".join(argv)
    return subprocess.run(["bash", "-c", command], capture_output=True, text=True, cwd=ROOT, timeout=300)


@pytest.mark.parametrize("config", ["config/arm.yaml", "config/paper.yaml"])
def test_a_wrench_beyond_its_limit_is_refused_in_one_line(config, tmp_path):
    proc = _bha("simulate", "--config", config, "--tip-force", "1e308", "0", "0", "--duration", "0.05",
                "--out", str(tmp_path))
    assert proc.returncode == 2
    assert proc.stderr.strip() == "bha: error: tip force of 1e+308 N not allowed: at most 100 N"


def test_a_state_outside_the_models_bounds_stops_simulate_and_static_in_one_line(tmp_path):
    # 90 N on the tip of the linear paper model at zero pressure: metres of deflection
    proc = _bha("simulate", "--config", "config/paper.yaml", "--pressures-bar", *["0"] * 6, "--tip-force", "90", "0",
                "0", "--duration", "2", "--out", str(tmp_path))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bha: error: time step at t = ")
    assert "outside the model's bounds" in lines[0]
    proc = _bha("static", "--config", "config/paper.yaml", "--pressures-bar", *["0"] * 6, "--tip-force", "90", "0",
                "0")
    assert proc.returncode == 2
    assert proc.stderr.strip().startswith("bha: error: static solve: largest ")
