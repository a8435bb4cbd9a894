"""`bha excite` end to end through the live suite (simulator, pressure_command, recorder),
then `bha identify` on the recorded bag: the simulated arm runs a config whose offset and
effective area are 15 % and 20 % off config/arm.yaml, and the fit finds them."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from bha_ros.bag import BagReader
from bha_ros.identify.config_out import scaled_entries, write_model_config
from ros_harness import node_env

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config" / "arm.yaml"
TRUE = {"bellows.offset": 1.15, "bellows.effective_area": 1.2}


def test_excite_records_through_the_gateway_and_identify_finds_the_arm(ros_domain_id, tmp_path):
    plant = tmp_path / "plant.yaml"
    entries = {k: (v, unit, "test: perturbed") for k, (v, unit) in scaled_entries(CONFIG, TRUE).items()}
    write_model_config(CONFIG, plant, entries, "the simulated arm of this test")
    bag = tmp_path / "excitation"
    env = node_env(ros_domain_id)
    run = subprocess.run([sys.executable, "-m", "bha_ros", "excite", "--config", str(plant), "--out", str(bag),
                          "--duration", "40", "--seed", "3", "--log-dir", str(tmp_path / "logs")],
                         env=env, capture_output=True, text=True, timeout=400, cwd=ROOT)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "[excite] 50 % (staircase)" in run.stderr and "[excite] 100 %" in run.stderr
    with BagReader(bag) as reader:
        topics = reader.topics
        # everything went through the gateway: it forwarded the set-points to the simulator
        assert topics["/bha/pressure_setpoint"].message_count >= 1900  # 40 s at 50 Hz
        assert topics["/bha/sim/pressure_command"].message_count > 100
        assert topics["/bha/tip_pose"].message_count >= 3900  # 100 Hz of simulated time
    fitted = tmp_path / "fitted.yaml"
    fit = subprocess.run([sys.executable, "-m", "bha_ros", "identify", str(bag), "--config", str(CONFIG),
                          "--fit", "bellows_offset", "effective_area", "valve_time_constant", "--out", str(fitted),
                          "--workers", "2", "--json"], env=env, capture_output=True, text=True, timeout=400, cwd=ROOT)
    assert fit.returncode == 0, fit.stderr[-3000:]
    report = json.loads(fit.stdout)
    est = {p["name"]: p for s in report["stages"] for p in s["parameters"]}
    assert est["bellows_offset"]["factor"] == pytest.approx(1.15, rel=0.02)
    assert est["effective_area"]["factor"] == pytest.approx(1.2, rel=0.02)
    # The simulator's valve lag (config/simulator.yaml: 0.05 s), DDS's dead time apart. The
    # dead time is searched in eighths of a 10 ms sample (test_identify's fractional-delay
    # case): a whole-sample search had put the sub-sample part into the time constant
    # (0.044-0.055 s in loaded runs); with it, 0.0498 s at load 8.7. 8 %: the executors' jitter
    # on a shared 2-core machine, which no delay model removes.
    assert est["valve_time_constant"]["value"] == pytest.approx(0.05, rel=0.08)
    assert 0.0 <= report["data"]["dead_time_s"] <= 0.03
