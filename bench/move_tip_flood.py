"""A flood of MoveTip goals at the controller (200 goals/s for 10 s by default); JSON out.

The sim backend runs in real time (simulator and the controller on the full model, pressure_command, the
controller on its default full model with truth feedback). Once set-points flow, goals go to
random reachable tips at `--rate` (1 s moves). Before the flood one goal asks for a 1e-9 s
move (below MIN_DURATION_S): `short_goal` is its result (must be aborted with a "duration:"
reason). Counted during the flood:

- sent, accepted, rejected (the admission limit), no_response (no goal response by the end);
- with_result (accepted goals that got a result), results by status;
- setpoint_rate_hz and largest_setpoint_gap_s over the flood, from the set-points' header
  stamps (the controller's clock when it published: the control loop itself, not the
  probe's delivery);
- controller_rate_hz, for comparison.

Usage: python bench/move_tip_flood.py [--duration 10] [--rate 200] [--seed 1]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from action_msgs.msg import GoalStatus  # noqa: E402
from geometry_msgs.msg import PointStamped, PoseStamped  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402

from bha_msgs.action import MoveTip  # noqa: E402
from bha_msgs.msg import BellowsPressures  # noqa: E402
from bha_ros.model.build import build_model  # noqa: E402
from bha_ros.nodes.move_tip_server import GOAL_REQUEST_QOS  # noqa: E402
from ros_harness import NodeProcesses, Probe, wait_until  # noqa: E402

CONTROLLER_RATE_HZ = 50.0  # the controller's default rate
# After the flood, how long the last accepted goals may take to end (a move plus settling), s.
_RESULTS_WAIT_S = 30.0
_STATUS = {GoalStatus.STATUS_SUCCEEDED: "succeeded", GoalStatus.STATUS_ABORTED: "aborted",
           GoalStatus.STATUS_CANCELED: "canceled"}


def reachable_tips(count: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Tips of the controller's own (full) model at random pressures: reachable by construction."""
    model = build_model("config/arm.yaml")
    return [model.static(rng.uniform(0.1e5, 1.0e5, 6)).tip_position_m.copy() for _ in range(count)]


def _point(target: np.ndarray) -> PointStamped:
    msg = PointStamped()
    msg.header.frame_id = "bha_base"
    msg.point.x, msg.point.y, msg.point.z = (float(v) for v in target)
    return msg


class Flood:
    """Sends goals from a timer on the probe's executor (its one thread: no rclpy object is
    shared between threads) and keeps every goal's response and result."""

    def __init__(self, probe: Probe, targets: list[np.ndarray], rate_hz: float, duration_s: float) -> None:
        # As deep as the server's: the responses to a flood must not be dropped here either.
        self.client = ActionClient(probe.node, MoveTip, "/bha/move_tip", goal_service_qos_profile=GOAL_REQUEST_QOS)
        self.targets, self.duration_s = targets, duration_s
        self.lock = threading.Lock()
        self.sent = self.accepted = self.rejected = 0
        self.results: list[tuple[int, str]] = []  # (status, message)
        self.t0 = self.t1 = 0.0
        self._probe, self._period_s = probe, 1.0 / rate_hz
        self._timer = None

    def start(self) -> None:
        self.t0 = time.monotonic()
        self._timer = self._probe.node.create_timer(self._period_s, self._send)

    @property
    def done_sending(self) -> bool:
        return self.t1 > 0

    def _send(self) -> None:
        now = time.monotonic()
        # Goals due since the last tick (a timer on a loaded machine fires late): the rate holds.
        due = int((now - self.t0) / self._period_s) + 1 - self.sent
        if now - self.t0 >= self.duration_s:
            self._timer.cancel()
            self.t1 = now
            return
        for _ in range(max(0, due)):
            goal = MoveTip.Goal(target=_point(self.targets[self.sent % len(self.targets)]), tolerance=2e-3,
                                duration=1.0)
            self.sent += 1
            self.client.send_goal_async(goal).add_done_callback(self._on_response)

    def _on_response(self, future) -> None:
        handle = future.result()
        with self.lock:
            if not handle.accepted:
                self.rejected += 1
                return
            self.accepted += 1
        handle.get_result_async().add_done_callback(self._on_result)

    def _on_result(self, future) -> None:
        res = future.result()
        with self.lock:
            self.results.append((res.status, res.result.message))


def _result_of(client: ActionClient, goal: MoveTip.Goal) -> dict:
    """Send one goal and wait for its end: {"accepted", "status", "message"}."""
    sent = client.send_goal_async(goal)
    wait_until(sent.done, 30, "the goal response")
    if not sent.result().accepted:
        return {"accepted": False, "status": None, "message": ""}
    result = sent.result().get_result_async()
    wait_until(result.done, 30, "the goal's result")
    res = result.result()
    return {"accepted": True, "status": _STATUS.get(res.status, str(res.status)), "message": res.result.message}


def gaps_s(stamps_s: list[float]) -> np.ndarray:
    return np.diff(np.sort(np.asarray(stamps_s, float)))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=10.0, help="flood length, s (default 10)")
    ap.add_argument("--rate", type=float, default=200.0, help="goals per second (default 200)")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    targets = reachable_tips(16, np.random.default_rng(args.seed))
    domain = int(os.environ.get("ROS_DOMAIN_ID") or 150 + os.getpid() % 50)

    with tempfile.TemporaryDirectory(prefix="bha_move_tip_flood_") as tmp:
        nodes = NodeProcesses(domain, Path(tmp))
        probe = Probe(domain, name="move_tip_flood")
        probe.subscribe(BellowsPressures, "/bha/pressure_setpoint", depth=500)
        probe.subscribe(PoseStamped, "/bha/tip_pose", depth=10)
        codes: dict[str, int] = {}
        failure = ""
        try:
            nodes.run("simulator")
            nodes.run("pressure_command")
            nodes.run("controller", "-p", "feedback:=truth")
            flood = Flood(probe, targets, args.rate, args.duration)
            wait_until(lambda: flood.client.server_is_ready() and probe.messages("/bha/tip_pose"), 180,
                       "the move_tip server and the simulator up")
            first = flood.client.send_goal_async(MoveTip.Goal(target=_point(targets[0]), tolerance=2e-3))
            wait_until(lambda: first.done() and len(probe.messages("/bha/pressure_setpoint")) > 50, 60,
                       "set-points flowing after a first goal")
            short_goal = _result_of(flood.client, MoveTip.Goal(target=_point(targets[1]), tolerance=2e-3,
                                                              duration=1e-9))
            flood.start()
            wait_until(lambda: flood.done_sending, args.duration + 60, "the flood sent")
            flood_end = time.monotonic()
            wait_until(lambda: flood.accepted + flood.rejected == flood.sent and len(flood.results) == flood.accepted,
                       _RESULTS_WAIT_S, "a response to every goal and a result to every accepted one")
        except AssertionError as exc:
            failure = (f"{exc} (sent {flood.sent}, accepted {flood.accepted}, rejected {flood.rejected}, "
                       f"results {len(flood.results)})")
        finally:
            with probe.lock:
                arrivals = list(probe.received["/bha/pressure_setpoint"])
            for name in ("controller", "pressure_command", "simulator"):
                codes[name] = nodes.stop_node(name)
            probe.close()
            nodes.stop()
        if any(codes.values()):
            raise SystemExit(f"exit codes {codes}: " + " | ".join(nodes.log(n)[-800:] for n in codes if codes[n]))
        if failure:
            raise SystemExit(f"[move_tip_flood] {failure}; controller log: {nodes.log('controller')[-1500:]}")

    # The flood window in the controller's clock (wall time, no sim time): from the first goal
    # sent to the last one sent; stamps are taken from the messages that arrived in it.
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for t, m in arrivals
              if flood.t0 <= t <= flood_end]
    gaps = gaps_s(stamps)
    span = stamps[-1] - stamps[0] if len(stamps) > 1 else 0.0
    with flood.lock:
        results = list(flood.results)
    by_status: dict[str, int] = {}
    for status, _ in results:
        by_status[_STATUS.get(status, str(status))] = by_status.get(_STATUS.get(status, str(status)), 0) + 1
    out = {
        "benchmark": "move_tip_flood",
        "duration_s": args.duration,
        "rate_goals_per_s": args.rate,
        "sent": flood.sent,
        "accepted": flood.accepted,
        "rejected": flood.rejected,
        "no_response": flood.sent - flood.accepted - flood.rejected,
        "with_result": len(results),
        "results": by_status,
        "last_result_message": results[-1][1] if results else None,
        "short_goal": short_goal,
        "controller_rate_hz": CONTROLLER_RATE_HZ,
        "setpoints_in_flood": len(stamps),
        "setpoint_rate_hz": round((len(stamps) - 1) / span, 2) if span > 0 else 0.0,
        "largest_setpoint_gap_s": round(float(gaps.max()), 4) if gaps.size else None,
        "setpoint_gap_p99_s": round(float(np.percentile(gaps, 99)), 4) if gaps.size else None,
    }
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
