"""`wait_until`, the one polling wait of the tests and benchmarks (no rclpy: the CAN tests
use it without a ROS graph)."""
from __future__ import annotations

import time
from collections.abc import Callable


def wait_until(condition: Callable[[], object], timeout_s: float, what: str, period_s: float = 0.01) -> None:
    """Poll `condition` every `period_s` seconds until it is true; fail the test naming
    `what` after `timeout_s` seconds (monotonic wall time)."""
    deadline = time.monotonic() + timeout_s
    while True:
        if condition():
            return
        if time.monotonic() >= deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(period_s)
