"""Every service of the suite has exactly one server, seen over DDS from the ROS graph.

Two nodes offering the same name (the controller's and the gateway's `enable` were both
/bha/enable) make a call reach either at random; so a node's own services are private
(~/name), and a call to /bha/pressure_command/enable always reaches the gateway.
"""
from __future__ import annotations

import subprocess
from collections import defaultdict

import pytest
from rclpy.node import NodeNameNonExistentError
from std_srvs.srv import SetBool

from bha_ros.processes import suite_nodes
from bha_ros.suite import SuiteOptions
from ros_harness import NodeProcesses, Probe, node_env
from waiting import wait_until

pytestmark = pytest.mark.ros

OWN_SERVICES = {
    "/bha/simulator/reset", "/bha/simulator/pause",
    "/bha/pressure_command/enable", "/bha/pressure_command/vent",
    "/bha/controller/enable",
}


def _servers(probe: Probe, names: list[str]) -> dict[str, list[str]]:
    """Service name -> the nodes (of `names`, in /bha) that offer it."""
    servers = defaultdict(list)
    for name in names:
        try:
            offered = probe.node.get_service_names_and_types_by_node(name, "/bha")
        except NodeNameNonExistentError:  # not (yet) on the graph
            continue
        for service, _types in offered:
            servers[service].append(name)
    return servers


def test_no_two_nodes_offer_the_same_service(ros_domain_id, tmp_path):
    # What `bha bringup --record` starts, with its installed params files.
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    suite = suite_nodes(SuiteOptions(record=str(tmp_path / "bag")))
    names = [n.executable for n in suite]
    assert {"simulator", "pressure_command", "controller", "recorder"} <= set(names)
    for node in suite:
        nodes.start(node)
    probe = Probe(ros_domain_id)
    try:
        # Each node's parameter services mark it as fully discovered.
        wait_until(lambda: OWN_SERVICES <= set(_servers(probe, names)) and all(
            f"/bha/{n}/get_parameters" in _servers(probe, names) for n in names), 90,
            "every node's services on the graph")
        servers = _servers(probe, names)
        shared = {service: offered for service, offered in servers.items() if len(offered) > 1}
        assert not shared, f"services with more than one server: {shared}"
        # The gateway's switch reaches the gateway, every time.
        for _ in range(3):
            reply = probe.call(SetBool, "/bha/pressure_command/enable", SetBool.Request(data=False))
            assert reply.success and reply.message == "disabled and venting"
        # The same switches as a user types them.
        for argv, said in ((["enable", "on"], "pressure_command: enabled"),
                           (["vent"], "pressure_command: venting"),
                           (["enable", "off", "--node", "controller"], "controller: disabled"),
                           (["enable", "on", "--node", "controller"], "controller: enabled")):
            done = subprocess.run(["bha", *argv], env=node_env(ros_domain_id), capture_output=True, text=True,
                                  timeout=90)
            assert done.returncode == 0 and said in done.stderr, (argv, done.stderr)
        wrong = subprocess.run(["bha", "enable", "on", "--namespace", "nobody", "--wait", "0.5"],
                               env=node_env(ros_domain_id), capture_output=True, text=True, timeout=90)
        assert wrong.returncode != 0
        assert wrong.stderr.strip().splitlines() == [
            f"bha: error: no service /nobody/pressure_command/enable after 0.5 s: is the node running "
            f"(in ROS_DOMAIN_ID {ros_domain_id})?"]
    finally:
        probe.close()
        for name in names:
            assert nodes.stop_node(name) == 0, nodes.log(name)
