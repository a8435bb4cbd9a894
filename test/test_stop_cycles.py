"""Every node stops within 2 s of SIGINT or SIGTERM: bench/stop_cycles.py's short form, a
SIGINT and a SIGTERM stop of each node once it is up (`python bench/stop_cycles.py` runs 50
cycles per node, stops during start-up included). The launch file itself is not cycled: the
ROS `launch` package is not installable here."""
from __future__ import annotations

import pytest
from test_bench_soak_flood import run_bench

pytestmark = pytest.mark.ros


def test_each_node_stops_within_2_s_of_sigint_and_of_sigterm(ros_domain_id):
    # Two nodes at a time: under 90 s on a 2-core machine.
    out = run_bench("stop_cycles.py", "--cycles", "2", "--parallel", "2", domain_id=ros_domain_id)
    assert set(out["nodes"]) == {"simulator_paper", "simulator_full", "pressure_command", "estimator",
                                 "controller", "recorder"}
    for label, node in out["nodes"].items():
        assert node["cycles"] == 2, label
        assert node["over_2_s"] == 0 and node["max_s"] <= out["limit_s"] == 2.0, (label, node)
        assert node["exit_codes"] == {"0": 2}, (label, node)  # both handled by the node: a clean stop
