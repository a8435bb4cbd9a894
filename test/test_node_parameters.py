"""Start-up parameter mistakes as a user makes them, against the installed executables, and
run-time parameter batches that must be applied whole or not at all."""
from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParametersAtomically
from rclpy.parameter import Parameter

from bha_ros.errors import BhaError
from bha_ros.nodes.parameters import ParamSpec, declare_all, on_change
from bha_ros.processes import find_executable
from bha_ros.share import share_file
from ros_harness import NodeProcesses, Probe, node_env
from waiting import wait_until

pytestmark = pytest.mark.ros

# A key of each node's installed params file, and the same key mistyped.
MISSPELT = {
    "simulator": ("real_time_factor", "real_time_fator"),
    "pressure_command": ("max_pressure", "max_presure"),
    "controller": ("feedback_timeout", "feedback_timeot"),
    "recorder": ("chunk_duration", "chunk_durations"),
}
# Where each node is without a namespace remap (the recorder records the namespace it is in).
FQN = {"simulator": "/bha/simulator", "pressure_command": "/bha/pressure_command",
       "controller": "/bha/controller", "recorder": "/recorder"}


def start(executable: str, *ros_args: str, domain_id: int, cwd: Path) -> subprocess.CompletedProcess:
    """The executable as `ros2 run bha_ros <executable> --ros-args ...` starts it."""
    return subprocess.run([str(find_executable(executable)), "--ros-args", *ros_args], cwd=cwd,
                          env=node_env(domain_id), capture_output=True, text=True, timeout=120)


def refused(result: subprocess.CompletedProcess, executable: str) -> str:
    """The one line a refused start printed (asserting exit status 2 and nothing else)."""
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and not result.stdout.strip(), result.stdout + result.stderr
    assert lines[0].startswith(f"[{executable}] error: "), lines[0]
    return lines[0]


@pytest.mark.parametrize("executable", sorted(MISSPELT))
def test_misspelt_key_in_the_installed_params_file_is_refused(executable, ros_domain_id, tmp_path):
    good, bad = MISSPELT[executable]
    text = share_file(f"config/{executable}.yaml").read_text()
    assert f"    {good}:" in text
    params = tmp_path / f"{executable}.yaml"
    params.write_text(text.replace(f"    {good}:", f"    {bad}:"))
    line = refused(start(executable, "--params-file", str(params), domain_id=ros_domain_id, cwd=tmp_path),
                   executable)
    assert line.endswith(f"params file {params}: node {FQN[executable]} has no parameter {bad!r} "
                         f"(did you mean {good!r}?)"), line


@pytest.mark.parametrize("executable", sorted(MISSPELT))
def test_override_without_a_name_is_refused_by_every_node(executable, ros_domain_id, tmp_path):
    line = refused(start(executable, "-p", ":=1", domain_id=ros_domain_id, cwd=tmp_path), executable)
    assert "-p :=1: no parameter name before ':='" in line


def _params(tmp_path: Path, name: str, content: bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(content)
    return path


@pytest.mark.parametrize("make_args,expected", [
    (lambda tmp: ["-p", "max_pressure:="], "-p max_pressure:=: no value after ':='"),
    (lambda tmp: ["-p", "max_presure:=50000.0"],
     "-p max_presure:=50000.0: node /bha/pressure_command has no parameter 'max_presure' "
     "(did you mean 'max_pressure'?)"),
    (lambda tmp: ["--params-file", f"{tmp}/missing.yaml"], "params file {tmp}/missing.yaml: no such file"),
    (lambda tmp: ["--params-file", str(_params(tmp, "bad.yaml", b"/**:\n  ros__parameters:\n    a: [1\n"))],
     "params file {tmp}/bad.yaml: invalid YAML at line 4, column 1"),
    (lambda tmp: ["--params-file", str(_params(tmp, "latin1.yaml", "# Druck für\n".encode("latin-1")))],
     "params file {tmp}/latin1.yaml: not UTF-8 text (byte 0xfc on line 1)"),
    (lambda tmp: ["--params-file", str(share_file("config/arm.yaml"))],
     f"params file {share_file('config/arm.yaml')}: not a ROS params file: key 'model' holds 'full'"),
    (lambda tmp: ["-p", "max_pressure:=2.0e5"],
     "-p max_pressure:=2.0e5: node /bha/pressure_command, parameter max_pressure: 200000.0 is not allowed; "
     "allowed: 0 .. 150000"),
    (lambda tmp: ["-p", "max_pressure:=high"],
     "-p max_pressure:=high: node /bha/pressure_command, parameter max_pressure: must be a number"),
    (lambda tmp: ["-p", "watchdog_action:=stop"],
     "parameter watchdog_action: 'stop' is not allowed; allowed: vent, hold"),
    # A value PyYAML reads but rcl refuses: rcl's own reason, still on one line.
    (lambda tmp: ["-p", "max_pressure:=[1, a]"], "bad ROS arguments: failed to initialize rcl: Couldn't parse"),
])
def test_gateway_start_up_mistakes_are_one_line(make_args, expected, ros_domain_id, tmp_path):
    line = refused(start("pressure_command", *make_args(tmp_path), domain_id=ros_domain_id, cwd=tmp_path),
                   "pressure_command")
    assert expected.format(tmp=tmp_path) in line, line


def test_installed_params_files_start_every_node(ros_domain_id, tmp_path):
    """The refusal of unknown keys must not refuse what the package itself ships."""
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    probe = Probe(ros_domain_id)
    try:
        for name in MISSPELT:
            extra = ["-p", f"output:={tmp_path}/bag"] if name == "recorder" else []
            nodes.run(name, "--params-file", str(share_file(f"config/{name}.yaml")), *extra)
        wait_until(lambda: {(n, "/bha") for n in MISSPELT} <= set(probe.node.get_node_names_and_namespaces()),
                   120, "every node on the graph")
    finally:
        probe.close()
        codes = {name: nodes.stop_node(name) for name in MISSPELT}
    assert codes == dict.fromkeys(MISSPELT, 0), {n: nodes.log(n) for n in MISSPELT}


def _double(name: str, value: float) -> ParameterMsg:
    return ParameterMsg(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))


def test_simulator_refuses_a_batch_whole(ros_domain_id, tmp_path):
    """`real_time_factor` 1 -> 0 needs a restart: the valve change in the same batch must not
    be applied either (it was, before the batch was checked first)."""
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.run("simulator", "-p", "model:=paper")
    probe = Probe(ros_domain_id)
    try:
        def valve_time_constant() -> float:
            reply = probe.call(GetParameters, "/bha/simulator/get_parameters",
                               GetParameters.Request(names=["valve_time_constant"]), timeout_s=60)
            return reply.values[0].double_value

        assert valve_time_constant() == 0.05
        batch = [_double("valve_time_constant", 0.2), _double("real_time_factor", 0.0)]
        reply = probe.call(SetParametersAtomically, "/bha/simulator/set_parameters_atomically",
                           SetParametersAtomically.Request(parameters=batch))
        assert not reply.result.successful and "needs a restart" in reply.result.reason
        assert valve_time_constant() == 0.05

        batch = [_double("valve_time_constant", 0.2), _double("real_time_factor", 2.0)]
        reply = probe.call(SetParametersAtomically, "/bha/simulator/set_parameters_atomically",
                           SetParametersAtomically.Request(parameters=batch))
        assert reply.result.successful, reply.result.reason
        assert valve_time_constant() == 0.2
    finally:
        probe.close()
        assert nodes.stop_node("simulator") == 0, nodes.log("simulator")


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[])
    yield ctx
    rclpy.shutdown(context=ctx)


SPECS = (
    ParamSpec("gain", 1.0, "a writable number", minimum=0.0, maximum=10.0),
    ParamSpec("mode", "a", "a writable choice", choices=("a", "b")),
    ParamSpec("fixed", 3, "read-only", read_only=True),
)


def test_on_change_applies_only_whole_valid_batches(context):
    node = rclpy.create_node("t", context=context)
    try:
        values = declare_all(node, SPECS)
        applied: list[dict] = []
        on_change(node, SPECS, values, applied.append,
                  check=lambda new: "gain above 5 needs mode b" if new["gain"] > 5 and new["mode"] != "b" else None)

        def batch(**kw) -> bool:
            return node.set_parameters_atomically([Parameter(k, value=v) for k, v in kw.items()]).successful

        assert not batch(gain=6.0)                 # the cross-parameter rule
        assert not batch(gain=2.0, mode="c")       # one bad choice refuses the valid gain too
        assert not batch(gain=2.0, fixed=4)        # rclpy's read-only check, same rule
        assert not batch(gain=20.0, mode="b")      # rclpy's range check
        assert values == {"gain": 1.0, "mode": "a", "fixed": 3} and applied == []
        assert batch(gain=6.0, mode="b")
        assert values == {"gain": 6.0, "mode": "b", "fixed": 3} and applied == [{"gain": 6.0, "mode": "b"}]
        assert node.get_parameter("gain").value == 6.0
    finally:
        node.destroy_node()


def test_overrides_given_to_the_constructor_are_checked_too(context):
    node = rclpy.create_node("t", context=context, parameter_overrides=[Parameter("gian", value=2.0)])
    try:
        with pytest.raises(BhaError, match=r"^node /t has no parameter 'gian' \(did you mean 'gain'\?\)$"):
            declare_all(node, SPECS)
    finally:
        node.destroy_node()
