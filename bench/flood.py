"""A 1 kHz flood of mixed-validity set-points at the gateway (pressure_command, sim backend,
the installed executable); JSON out.

Half the set-points are valid, on a 1 kPa grid, in every form the gateway takes: the six
bellows in order or by name, all eight channels in order, rotation and/or gripper alone by
name (channels not given keep their value: commands are explained channel by channel); the
other half break one rule each: NaN, +-inf, negative, above max_pressure, 1e308,
too few or too many values, an unknown, duplicate or missing channel name, some bellows
beside the gripper (those carry in-range values off the grid, so one forwarded would be
seen). A witness node takes every command the gateway forwards on sim/pressure_command
(all eight channels). The gateway runs with a slew rate so high that each forwarded command
is a target itself (no intermediate values), so:

- invalid_forwarded: forwarded commands with a value that is not finite, < 0, > max, or
  that equal no valid set-point sent (nor the all-zero start): must be 0;
- lost: set-points sent that the gateway neither accepted nor rejected (its diagnostics);
- missed_output_periods: gaps in the forwarded stream longer than 1.5 output periods,
  counted in whole periods (the gateway forwards on every accepted set-point and at least
  at its output rate while the target changes);
- gateway_rss_growth_kib: resident memory at the end minus after the first second.

Usage: python bench/flood.py [--duration 60] [--rate 1000] [--seed 1]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from soak import Witness, missed_periods, out_of_range, rss_kib  # noqa: E402

from bha_msgs.msg import BellowsPressures  # noqa: E402
from bha_ros.command.validate import HARDWARE_MAX_PRESSURE_PA  # noqa: E402
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES, END_EFFECTOR_NAMES  # noqa: E402
from ros_harness import NodeProcesses  # noqa: E402
from waiting import wait_until  # noqa: E402

OUTPUT_RATE_HZ = 100.0  # the gateway's default output_rate
GATEWAY = "/bha/pressure_command"
# A forwarded command is explained by a valid set-point sent at most this long before it, s.
_EXPLAIN_WINDOW_S = 0.5
INVALID_KINDS = ("nan", "inf", "-inf", "negative", "above_max", "huge", "too_few", "too_many",
                 "unknown_name", "duplicate_name", "missing_name", "partial_bellows")
VALID_KINDS = ("bellows", "bellows_named", "all_eight", "end_effector")


def _grid(rng: np.random.Generator, count: int) -> list[float]:
    return [1000.0 * float(k) for k in rng.integers(0, int(HARDWARE_MAX_PRESSURE_PA // 1000) + 1, count)]


def make_setpoint(rng: np.random.Generator, valid: bool) -> tuple[list[str], list[float], str]:
    """(names, pressures, kind): a valid one on the 1 kPa grid, or one breaking one rule."""
    names = list(BELLOWS_NAMES)
    grid = _grid(rng, 6)
    if valid:
        kind = VALID_KINDS[int(rng.integers(len(VALID_KINDS)))]
        if kind == "bellows":
            return [], grid, kind
        if kind == "bellows_named":
            order = rng.permutation(6)
            return [names[i] for i in order], [grid[i] for i in order], kind
        if kind == "all_eight":
            return [], grid + _grid(rng, 2), kind
        ends = [n for n in END_EFFECTOR_NAMES if rng.random() < 0.5] or [END_EFFECTOR_NAMES[0]]
        return ends, _grid(rng, len(ends)), kind
    kind = INVALID_KINDS[int(rng.integers(len(INVALID_KINDS)))]
    off = [v + 500.0 if v < HARDWARE_MAX_PRESSURE_PA else v - 500.0 for v in grid]  # in range, off the grid
    bad = list(off)
    slot = int(rng.integers(6))
    if kind in ("nan", "inf", "-inf", "negative", "above_max", "huge"):
        bad[slot] = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf, "negative": -1000.0,
                     "above_max": HARDWARE_MAX_PRESSURE_PA + 1.0, "huge": 1e308}[kind]
        return [], bad, kind
    if kind == "too_few":
        return [], bad[:5], kind
    if kind == "too_many":
        return [], bad + [500.0], kind  # 7: neither the bellows nor all eight
    if kind == "unknown_name":
        return names[:5] + ["s3_b1"], bad, kind
    if kind == "duplicate_name":
        return names[:5] + [names[0]], bad, kind
    if kind == "partial_bellows":
        return names[:2] + ["gripper"], bad[:3], kind
    return names[:5], bad[:5], kind  # missing_name


def given_channels(names: list[str], values: list[float]) -> tuple[float, ...]:
    """A valid set-point's value of each channel in CHANNEL_NAMES order, NaN where it gives none
    (the gateway keeps that channel's value)."""
    if not names:
        names = list(CHANNEL_NAMES if len(values) == len(CHANNEL_NAMES) else BELLOWS_NAMES)
    given = dict(zip(names, values))
    return tuple(given.get(name, math.nan) for name in CHANNEL_NAMES)


def count_invalid(arrivals: list[float], commands: list[np.ndarray],
                  valid_sent: list[tuple[float, tuple[float, ...]]]) -> int:
    """Forwarded commands no valid set-point explains. A command is explained when every
    value is a pressure the arm may get, none carries the off-grid mark of the invalid
    set-points (500 Pa mod 1 kPa: a slew step that reaches its target copies it), and each
    channel either kept its value or is a valid set-point's value for it, or a slew step from
    the previous command towards one, sent in the _EXPLAIN_WINDOW_S before the command arrived.
    `valid_sent`: (sent at, each channel's value, NaN where the set-point gave none). Channel
    by channel, because a set-point may give some channels only: a valid one that DDS lost on
    a loaded machine must not make the next ones unexplainable."""
    sent_at = np.array([t for t, _ in valid_sent])
    sent = np.array([v for _, v in valid_sent])
    width = sent.shape[1]  # channels per command: those of the set-points
    invalid, previous = 0, np.zeros(width)
    for arrived, cmd in zip(arrivals, commands):
        if (out_of_range(cmd, HARDWARE_MAX_PRESSURE_PA) or cmd.size != width
                or np.any(np.isclose(np.mod(cmd, 1000.0), 500.0, atol=1e-6))):
            invalid += 1
            previous = cmd if cmd.size == width else previous
            continue
        recent = sent[(sent_at <= arrived) & (sent_at >= arrived - _EXPLAIN_WINDOW_S)]
        recent = np.vstack([recent, np.zeros(width)])  # the start and a vent are all-zero targets
        lo, hi = np.fmin(previous, recent), np.fmax(previous, recent)  # NaN (not given): previous only
        explained = np.any((cmd >= lo - 1e-6) & (cmd <= hi + 1e-6), axis=0)
        if not explained.all():
            invalid += 1
        previous = cmd
    return invalid


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=60.0, help="flood length, s (default 60)")
    ap.add_argument("--rate", type=float, default=1000.0, help="set-points per second (default 1000)")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    # A domain of its own unless the caller chose one (a test does).
    domain = int(os.environ.get("ROS_DOMAIN_ID") or 100 + os.getpid() % 50)

    with tempfile.TemporaryDirectory(prefix="bha_flood_") as tmp:
        nodes = NodeProcesses(domain, Path(tmp))
        witness = Witness(domain)
        try:
            witness.keep(BellowsPressures, "/bha/sim/pressure_command",
                         lambda m: np.array([dict(zip(m.names, m.pressures))[n] for n in CHANNEL_NAMES]))
            gateway = nodes.run("pressure_command", "-p", "slew_rate:=1e9")
            pub = witness.node.create_publisher(BellowsPressures, "/bha/pressure_setpoint", 1000)
            wait_until(lambda: pub.get_subscription_count() > 0 and witness.status.get(GATEWAY), 60,
                       "the gateway to subscribe and report")
            # (sent at, each channel's value or NaN): the start is all zero
            valid_sent: list[tuple[float, tuple[float, ...]]] = [(0.0, (0.0,) * len(CHANNEL_NAMES))]
            kinds: dict[str, int] = {}
            n = int(args.duration * args.rate)
            t0 = time.monotonic()
            rss_start = None
            for i in range(n):
                delay = t0 + i / args.rate - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                if rss_start is None and time.monotonic() - t0 >= 1.0:
                    rss_start = rss_kib(gateway.pid)
                valid = bool(rng.random() < 0.5)
                names, values, kind = make_setpoint(rng, valid)
                kinds[kind] = kinds.get(kind, 0) + 1
                if valid:
                    valid_sent.append((time.monotonic(), given_channels(names, values)))
                msg = BellowsPressures(names=names, pressures=values)
                msg.header.stamp = witness.node.get_clock().now().to_msg()
                pub.publish(msg)
            elapsed = time.monotonic() - t0
            rss_end = rss_kib(gateway.pid)
            accepted = witness.settled(GATEWAY, "accepted")
            rejected = witness.counter(GATEWAY, "rejected")
            reasons = {k[len("rejected_"):]: witness.counter(GATEWAY, k)
                       for k in witness.status[GATEWAY] if k.startswith("rejected_")}
        finally:
            witness.close()
            nodes.stop()

    arrivals = witness.arrivals("/bha/sim/pressure_command")
    forwarded = witness.messages("/bha/sim/pressure_command")
    invalid = count_invalid(arrivals, forwarded, valid_sent)
    during = [t for t in arrivals if t0 + 1.0 <= t <= t0 + elapsed]
    result = {
        "benchmark": "flood",
        "duration_s": round(elapsed, 3),
        "rate_hz_asked": args.rate,
        "rate_hz_sent": round(n / elapsed, 1),
        "sent": n,
        "sent_by_kind": dict(sorted(kinds.items())),
        "accepted": accepted,
        "rejected": rejected,
        "rejected_by_reason": reasons,
        "lost": n - accepted - rejected,
        "forwarded": len(forwarded),
        "invalid_forwarded": invalid,
        "missed_output_periods": missed_periods(during, 1.0 / OUTPUT_RATE_HZ),
        "gateway_rss_start_kib": rss_start,
        "gateway_rss_growth_kib": None if rss_start is None else rss_end - rss_start,
    }
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
