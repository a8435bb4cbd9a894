"""Every service of the suite has exactly one server, seen over DDS from the ROS graph.

Two nodes offering the same name (the controller's and the gateway's `enable` were both
/bha/enable) make a call reach either at random; so a node's own services are private
(~/name), and a call to /bha/pressure_command/enable always reaches the gateway.
"""
from __future__ import annotations

from collections import defaultdict

import pytest
from rclpy.node import NodeNameNonExistentError
from std_srvs.srv import SetBool

from ros_harness import NodeProcesses, Probe, wait_until

pytestmark = pytest.mark.ros

NODES = ("simulator", "pressure_command", "controller", "recorder")
OWN_SERVICES = {
    "/bha/simulator/reset", "/bha/simulator/pause",
    "/bha/pressure_command/enable", "/bha/pressure_command/vent",
    "/bha/controller/enable",
}


def _servers(probe: Probe) -> dict[str, list[str]]:
    """Service name -> the nodes (of NODES, in /bha) that offer it."""
    servers = defaultdict(list)
    for name in NODES:
        try:
            offered = probe.node.get_service_names_and_types_by_node(name, "/bha")
        except NodeNameNonExistentError:  # not (yet) on the graph
            continue
        for service, _types in offered:
            servers[service].append(name)
    return servers


def test_no_two_nodes_offer_the_same_service(ros_domain_id, tmp_path):
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.start("simulator", "-p", "model:=paper")
    nodes.start("pressure_command")
    nodes.start("controller")
    nodes.start("recorder", "-p", f"output:={tmp_path / 'bag'}")
    probe = Probe(ros_domain_id)
    try:
        # Each node's parameter services mark it as fully discovered.
        wait_until(lambda: OWN_SERVICES <= set(_servers(probe)) and all(
            f"/bha/{n}/get_parameters" in _servers(probe) for n in NODES), 90, "every node's services on the graph")
        servers = _servers(probe)
        shared = {service: offered for service, offered in servers.items() if len(offered) > 1}
        assert not shared, f"services with more than one server: {shared}"
        # The gateway's switch reaches the gateway, every time.
        for _ in range(3):
            reply = probe.call(SetBool, "/bha/pressure_command/enable", SetBool.Request(data=False))
            assert reply.success and reply.message == "disabled and venting"
    finally:
        probe.close()
        for name in NODES:
            assert nodes.stop(name) == 0, nodes.log(name)
