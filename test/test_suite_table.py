"""One table of the suite: `bha bringup`, the launch file and `bha demo` start the same graph
(the same executables, in the same order, with the same parameters), and the table refuses
options that do not go together."""
from __future__ import annotations

from pathlib import Path

import pytest
from launch_stub import load_launch_file

from bha_ros import demo
from bha_ros.errors import BhaError
from bha_ros.processes import NodeProcess, suite_nodes
from bha_ros.share import share_file
from bha_ros.suite import Role, SuiteOptions, suite_table
from bha_ros.supervision.supervisor import supervisor_environment

# Option sets a user reaches through both bringup and the launch file.
CASES = [
    SuiteOptions(),
    SuiteOptions(model="paper"),
    SuiteOptions(record="out/bag", feedback="truth", namespace="arm2", view=True),
    SuiteOptions(robotino_bridge=True),
    SuiteOptions(backend="can", interface="pcan", channel="PCAN_USBBUS1", feedback="/mocap/tip", watchdog_port=5001),
    SuiteOptions(backend="can", controller=False, can_config="/etc/bha/can.yaml", record="b", watchdog_port=5002,
                 robotino_bridge=True),
    SuiteOptions(policy="/policies/reach.npz"),
    SuiteOptions(backend="can", policy="/policies/reach.npz", watchdog_port=5004),
]


def _text(value: object) -> str:
    return str(value).lower() if isinstance(value, bool) else str(value)


def _from_process(node: NodeProcess) -> tuple:
    """(executable, namespace, params file, parameters) out of a process's ROS arguments, or
    (executable, its arguments) for a process that is not a ROS node."""
    args = node.ros_args
    if not node.ros:
        return node.executable, args
    namespace = next(a.removeprefix("__ns:=") for a in args if a.startswith("__ns:="))
    params_file = args[args.index("--params-file") + 1]
    overrides = dict(args[i + 1].split(":=", 1) for i, a in enumerate(args) if a == "-p")
    return node.executable, namespace, params_file, overrides


def _from_launch(action) -> tuple:
    if type(action).__name__ == "ExecuteProcess":
        exe, *args = action.kwargs["cmd"]
        return Path(exe).name, args
    assert action.kwargs["additional_env"] == supervisor_environment()  # the nodes stop with the launch
    params_file, overrides = action.kwargs["parameters"]
    return (action.kwargs["executable"], "/" + action.kwargs["namespace"], params_file,
            {k: _text(v) for k, v in overrides.items()})


def _launch_arguments(o: SuiteOptions) -> dict[str, str]:
    return {"backend": o.backend, "model": o.model, "namespace": o.namespace, "controller": _text(o.controller),
            "record": o.record, "feedback": o.feedback, "can_config": o.can_config, "interface": o.interface,
            "channel": o.channel, "view": _text(o.view), "robotino_bridge": _text(o.robotino_bridge),
            "policy": o.policy, "rviz": "false"}


@pytest.mark.parametrize("options", CASES,
                         ids=lambda o: f"{o.backend}-{o.model}-{o.feedback}{'-policy' if o.policy else ''}")
def test_bringup_and_the_launch_file_start_the_same_graph(monkeypatch, options):
    launch = load_launch_file(monkeypatch)
    monkeypatch.setattr(launch, "free_udp_port", lambda: options.watchdog_port)  # bringup's pick, here
    launched = [_from_launch(a) for a in launch.suite_actions(_launch_arguments(options))
                if type(a).__name__ in ("Node", "ExecuteProcess")]
    started = [_from_process(n) for n in suite_nodes(options)]
    assert launched == started
    assert [node[0] for node in started] == [spec.executable for spec in suite_table(options)]


def test_the_demo_starts_bringups_graph_with_its_own_tuning(tmp_path):
    bag = tmp_path / "bag"
    full = demo.full_options("sim", bag, "", 1.0)
    bringup = SuiteOptions(namespace=full.namespace, record=str(bag))
    assert [s.executable for s in suite_table(full)] == [s.executable for s in suite_table(bringup)]
    for tuned, plain in zip(suite_table(full), suite_table(bringup)):
        # The demo only adds its clock and pacing to what bringup sets, and the controller's law
        # (`bha demo --control-law`, the controller's own parameter: not a wiring the table decides).
        assert plain.parameters.items() <= tuned.parameters.items(), tuned.executable
        assert set(tuned.parameters) - set(plain.parameters) <= {"use_sim_time", "publish_clock", "real_time_factor",
                                                                 "control_law"}
    on_can = suite_table(demo.full_options("can", bag, "ws://127.0.0.1:5000/", 1.0))
    bringup_can = SuiteOptions(backend="can", namespace=full.namespace, record=str(bag),
                               virtual_arm_bus="ws://127.0.0.1:5000/", watchdog_port=on_can[1].parameters["port"])
    assert [s.executable for s in on_can] == [s.executable for s in suite_table(bringup_can)]
    assert on_can[0].role is Role.TERMINAL and on_can[0].parameters["can_terminal"] == "remote:ws://127.0.0.1:5000/"
    assert on_can[1].role is Role.WATCHDOG and on_can[1].parameters["channel"] == "ws://127.0.0.1:5000/"
    assert on_can[2].parameters["backend"] == "can" and on_can[3].parameters["pressure_topic"] == "pressure"
    paper = suite_table(demo.paper_options(bag))
    assert [s.executable for s in paper] == ["simulator", "pressure_command", "recorder"]


def test_the_table_per_backend():
    sim = {s.executable: s.parameters for s in suite_table(SuiteOptions())}
    assert list(sim) == ["simulator", "pressure_command", "estimator", "controller"]
    assert sim["estimator"]["pressure_topic"] == "pressure_readback" and sim["pressure_command"]["backend"] == "sim"
    can = {s.executable: s.parameters for s in suite_table(SuiteOptions(backend="can", interface="pcan",
                                                                        watchdog_port=5003))}
    # The arm is real: no simulator; its gateway beside an independent watchdog on the same bus.
    assert list(can) == ["gateway_watchdog", "pressure_command", "estimator", "controller"]
    assert can["pressure_command"] == {"backend": "can", "interface": "pcan", "watchdog_port": 5003}
    assert can["gateway_watchdog"] == {"port": 5003, "interface": "pcan"}
    assert can["estimator"]["pressure_topic"] == "pressure"
    assert [s.executable for s in suite_table(SuiteOptions(model="paper"))] == ["simulator", "pressure_command"]
    params = share_file("config/recorder.yaml")
    assert Path(suite_nodes(SuiteOptions(record="x"))[-1].ros_args[3]) == params
    assert "viewer" not in sim
    viewed = suite_table(SuiteOptions(model="paper", view=True))
    assert [s.executable for s in viewed] == ["simulator", "pressure_command", "viewer"]
    assert Path(suite_nodes(SuiteOptions(view=True))[-1].ros_args[3]) == share_file("config/viewer.yaml")
    # The vendor's interface: after the gateway and the controller, on the measured pressures of its backend.
    bridged = {s.executable: s.parameters for s in suite_table(SuiteOptions(robotino_bridge=True, sim_time=True))}
    assert list(bridged)[-1] == "robotino_bridge" and "robotino_bridge" not in sim
    assert bridged["robotino_bridge"] == {"backend": "sim", "pressure_topic": "pressure_readback", "use_sim_time": True}
    bridged_can = suite_table(SuiteOptions(backend="can", robotino_bridge=True, watchdog_port=5004))
    assert bridged_can[-1].parameters == {"backend": "can", "pressure_topic": "pressure"}
    # A policy runs on the controller, its observation's pressures from where the estimator's come.
    assert "policy" not in sim["controller"]
    for backend, port, pressures in (("sim", 0, "pressure_readback"), ("can", 5005, "pressure")):
        table = {s.executable: s.parameters for s in suite_table(SuiteOptions(backend=backend, policy="/p.npz",
                                                                              watchdog_port=port))}
        assert table["controller"]["policy"] == "/p.npz" and table["controller"]["pressure_topic"] == pressures


@pytest.mark.parametrize(("options", "message"), [
    (dict(backend="serial"), r"backend 'serial' not allowed; allowed: sim, can"),
    (dict(model="rigid"), r"model 'rigid' not allowed; allowed: full, paper"),
    (dict(interface="pcan"), r"need --backend can"),
    (dict(virtual_arm_bus="ws://127.0.0.1:1/"), r"--virtual-arm needs --backend can"),
    (dict(backend="can", virtual_arm_bus="ws://127.0.0.1:1/", channel="can0", watchdog_port=1),
     r"brings its own loopback bus"),
    (dict(backend="can"), r"watchdog_port 0: the CAN backend runs with an independent watchdog"),
    (dict(watchdog_port=5000), r"guards the CAN backend's terminal only"),
    (dict(overrides={"rviz": {}}), r"overrides for rviz: not a node of the suite"),
    (dict(overrides={"pressure_command": {"backend": "can"}}), r"pressure_command: backend: set by the suite"),
    (dict(robotino_bridge=True, overrides={"robotino_bridge": {"backend": "can"}}),
     r"robotino_bridge: backend: set by the suite"),
    (dict(feedback=""), r"feedback must be estimate, truth or a PoseStamped topic"),
    (dict(policy="/p.npz", controller=False), r"--policy runs on the controller: it needs the controller"),
    (dict(policy="/p.npz", model="paper"), r"--policy runs on the controller"),
    (dict(overrides={"controller": {"policy": "/p.npz"}}), r"controller: policy: set by the suite"),
])
def test_options_that_do_not_go_together_are_refused(options, message):
    with pytest.raises(BhaError, match=message):
        suite_table(SuiteOptions(**options))
