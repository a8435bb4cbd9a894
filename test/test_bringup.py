"""`bha bringup` starts the suite as processes and Ctrl-C (SIGINT) stops every one of them."""
from __future__ import annotations

import signal
import subprocess
import sys

import pytest

from bha_ros.cli import main as bha
from bha_ros.processes import suite_nodes
from bha_ros.suite import SuiteOptions
from ros_harness import Probe, node_env
from waiting import wait_until

pytestmark = pytest.mark.ros


def test_bringup_paper_model_starts_the_suite_and_ctrl_c_stops_all(ros_domain_id, tmp_path):
    # --model paper without --no-controller: the controller is left out, with a note.
    proc = subprocess.Popen([sys.executable, "-m", "bha_ros", "bringup", "--model", "paper",
                             "--log-dir", str(tmp_path)], env=node_env(ros_domain_id),
                            stderr=subprocess.PIPE, text=True)
    probe = Probe(ros_domain_id)
    try:
        up = {("simulator", "/bha"), ("pressure_command", "/bha")}
        wait_until(lambda: up <= set(probe.node.get_node_names_and_namespaces()), 60, "the suite on the graph")
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
        assert proc.returncode == 0, err
        assert "did not stop" not in err, err
        assert "controller is not started with --model paper" in err, err
        assert not (tmp_path / "controller.log").exists()
        wait_until(lambda: not (up & set(probe.node.get_node_names_and_namespaces())), 30,
                   "every node gone from the graph")
    finally:
        if proc.poll() is None:
            proc.kill()
        probe.close()


def test_can_options_need_the_can_backend(capsys):
    assert bha(["bringup", "--interface", "pcan"]) == 2
    assert "need --backend can" in capsys.readouterr().err


def test_bad_can_settings_file_is_refused_before_anything_starts(tmp_path, capsys):
    bad = tmp_path / "can.yaml"
    bad.write_text("bus: {}\n")
    assert bha(["bringup", "--backend", "can", "--can-config", str(bad)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "started" not in err


def test_a_wrong_policy_file_is_refused_before_anything_starts(tmp_path, capsys):
    assert bha(["bringup", "--policy", str(tmp_path / "missing.npz")]) == 2
    err = capsys.readouterr().err
    assert f"{tmp_path / 'missing.npz'}: no such file" in err and "started" not in err
    (tmp_path / "text.npz").write_text("not a policy")
    assert bha(["bringup", "--policy", str(tmp_path / "text.npz"), "--no-controller"]) == 2
    assert "not an .npz policy file" in capsys.readouterr().err


def test_virtual_arm_needs_the_can_backend(capsys):
    assert bha(["bringup", "--virtual-arm"]) == 2
    assert "--virtual-arm needs --backend can" in capsys.readouterr().err


def test_virtual_arm_suite_talks_over_the_loopback_bus():
    nodes = suite_nodes(SuiteOptions(backend="can", virtual_arm_bus="ws://127.0.0.1:5000/", watchdog_port=5001))
    assert [n.executable for n in nodes] == ["simulator", "gateway_watchdog", "pressure_command", "estimator",
                                             "controller"]
    sim, watchdog, gateway, estimator = (" ".join(n.ros_args) for n in nodes[:4])
    assert watchdog == "--port 5001 --interface remote --channel ws://127.0.0.1:5000/"
    assert "watchdog_port:=5001" in gateway
    assert "can_terminal:=remote:ws://127.0.0.1:5000/" in sim
    assert "backend:=can" in gateway and "interface:=remote" in gateway and "channel:=ws://127.0.0.1:5000/" in gateway
    assert "pressure_topic:=pressure" in estimator  # the gateway's CAN read-back, as on hardware
    # The other nodes wait until the virtual arm's terminal answers (and the watchdog listens);
    # the watchdog stops after the gateway, the virtual arm last.
    assert nodes[0].ready is not None and nodes[1].ready is not None
    assert [n.stop_order for n in nodes] == [2, 1, 0, 0, 0]
