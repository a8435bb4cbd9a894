"""Test-wide settings: localhost-only DDS and a distinct ROS domain per test process."""
from __future__ import annotations

import itertools
import os

import pytest

# Never let a test's DDS traffic leave the machine, and keep parallel test processes
# (two CI runs, a developer's shell) from seeing each other: the domain id is derived
# from the process id unless the caller pinned one.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
_BASE_DOMAIN = int(os.environ.get("BHA_TEST_DOMAIN_BASE", 10 + (os.getpid() % 40) * 2))
os.environ["ROS_DOMAIN_ID"] = str(_BASE_DOMAIN)
_domains = itertools.count(0)


def _next_domain() -> int:
    # Step 83, coprime with 220: a process reuses an id only after 220 tests, so a node a test
    # failed to stop cannot reach a later test's graph.
    return 10 + (_BASE_DOMAIN - 10 + next(_domains) * 83 + 1) % 220


@pytest.fixture
def ros_domain_id() -> int:
    """A ROS domain id of its own for one test and its child processes (10..229)."""
    return _next_domain()


@pytest.fixture(scope="module")
def module_domain_id() -> int:
    """A ROS domain id shared by the tests of one module (a graph kept up between them)."""
    return _next_domain()
