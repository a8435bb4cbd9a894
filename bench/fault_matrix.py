"""Fault matrix: every single fault of the CAN rig, and how long the terminal stayed inflated.

The rig is the lab's, with the valve-terminal emulator for the arm: a python-can-remote
loopback bus (127.0.0.1), the emulator on it (in this process, so that its pressures can
be sampled every 5 ms), `bha bringup --backend can --interface remote --channel ws://...
--no-controller` (gateway, its independent watchdog, estimator), the gateway activated with
`bha lifecycle`, and a set-point source in this process holding 0.5 bar on every bellows at
20 Hz. For each fault, from a fresh rig: the source holds the arm at 0.5 bar, the fault is
injected, and the emulator's pressures are sampled until every channel is below 20 mbar.

Per fault: `inflated_s`, the time from the fault until the terminal was below 20 mbar on
every channel (null: not within the time limit), `refused` for faults the suite refuses
outright, and what the run printed that says why. Goal: every `inflated_s` <= 1.5 s.

Faults: gateway SIGKILL; gateway frozen (SIGSTOP) 5 s, then SIGCONT (also: the largest step of
the terminal's set-point in the 2 s after it resumed, mbar); watchdog SIGKILL; supervisor
(bringup) SIGKILL; supervisor SIGHUP (its terminal closed); the set-point source gone;
use_sim_time switched on the running gateway (refused; the source then stops, the gateway's
watchdog on the steady clock vents); the bus silent for 3 s (the terminal cannot be reached:
how long after the link returns it is vented, with the source gone meanwhile); a second
set-point source beside the owner (refused: the terminal never gets its values); a second
`bha bringup` for the same arm (refused: it exits non-zero naming the first gateway). For
the refused faults `inflated_s` is the vent after the owner's source then stops.

Usage: python bench/fault_matrix.py [--only NAME ...] [--limit 15]
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from can_rig import HOLD_BAR, Rig, left_running  # noqa: E402
from rcl_interfaces.msg import Parameter as ParameterMsg  # noqa: E402
from rcl_interfaces.msg import ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402

from bha_msgs.msg import BellowsPressures  # noqa: E402
from bha_ros import progress  # noqa: E402


# --- the faults: each injects at t0 and returns what it measured ------------------------------
def kill(name: str, sig: int = signal.SIGKILL) -> Callable[[Rig, float], dict]:
    def fault(rig: Rig, limit_s: float) -> dict:
        target = rig.bringup.pid if name == "bringup" else rig.pid(name)
        t0 = time.monotonic()
        os.kill(target, sig)
        result = {"inflated_s": rig.vented_after(t0, limit_s)}
        if name == "bringup":
            time.sleep(2.0)
            result["left_running_2s_after"] = left_running(rig, ("pressure_command", "estimator"))
        return result

    return fault


def freeze(rig: Rig, limit_s: float) -> dict:
    gateway = rig.pid("pressure_command")
    t0 = time.monotonic()
    os.kill(gateway, signal.SIGSTOP)
    inflated = rig.vented_after(t0, min(limit_s, 5.0))
    time.sleep(max(0.0, 5.0 - (time.monotonic() - t0)))
    os.kill(gateway, signal.SIGCONT)
    resumed = time.monotonic()
    setpoints, largest_step = list(rig.emulator.setpoints_mbar), 0
    while time.monotonic() - resumed < 2.0:
        now = list(rig.emulator.setpoints_mbar)
        largest_step = max(largest_step, max(abs(a - b) for a, b in zip(now, setpoints)))
        setpoints = now
        time.sleep(0.002)
    return {"inflated_s": inflated, "frozen_s": 5.0, "largest_setpoint_step_after_resume_mbar": largest_step,
            "gateway_running_after_resume": Path(f"/proc/{gateway}").exists()}


def source_gone(rig: Rig, limit_s: float) -> dict:
    t0 = time.monotonic()
    rig.stop_source()
    return {"inflated_s": rig.vented_after(t0, limit_s)}


def clock_switched(rig: Rig, limit_s: float) -> dict:
    request = SetParameters.Request(parameters=[ParameterMsg(
        name="use_sim_time", value=ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=True))])
    reply = rig.probe.call(SetParameters, "/bha/pressure_command/set_parameters", request)
    refused = not reply.results[0].successful
    t0 = time.monotonic()  # no clock on the graph: had it been taken, the timers would stop now
    rig.stop_source()
    return {"refused": refused, "reason": reply.results[0].reason, "inflated_s": rig.vented_after(t0, limit_s)}


def bus_silent(rig: Rig, limit_s: float) -> dict:
    t0 = time.monotonic()
    rig.emulator.silent = True
    rig.stop_source()
    time.sleep(3.0)
    rig.emulator.silent = False
    back = time.monotonic()
    vented = rig.vented_after(back, limit_s)
    return {"unreachable_s": 3.0, "inflated_s": None if vented is None else round(back - t0 + vented, 3),
            "vented_after_link_back_s": vented}


def second_writer(rig: Rig, limit_s: float) -> dict:
    """A second source (not taking over) sends 1.0 bar for 2 s beside the owner's 0.5 bar."""
    pub = rig.probe.node.create_publisher(BellowsPressures, "/bha/pressure_setpoint", 10)
    highest, end = 0, time.monotonic() + 2.0
    while time.monotonic() < end:
        pub.publish(BellowsPressures(pressures=[1.0e5] * 6, source="second_writer"))
        highest = max(highest, *rig.emulator.setpoints_mbar)
        time.sleep(0.02)
    t0 = time.monotonic()
    rig.stop_source()
    return {"refused": highest == HOLD_BAR * 1000, "terminal_highest_setpoint_mbar": highest,
            "inflated_s": rig.vented_after(t0, limit_s)}


def second_suite(rig: Rig, limit_s: float) -> dict:
    """A second `bha bringup` for the same arm (namespace, domain, bus)."""
    err = rig.work / "second_bringup.err"
    with open(err, "w") as out:
        second = subprocess.run([sys.executable, "-m", "bha_ros", "bringup", "--backend", "can", "--interface",
                                 "remote", "--channel", rig.url, "--no-controller"], env=rig.env, stdout=out,
                                stderr=subprocess.STDOUT, timeout=120)
    said = [line for line in err.read_text().splitlines() if "already driven" in line][:1]
    highest = max(rig.emulator.setpoints_mbar)
    t0 = time.monotonic()
    rig.stop_source()
    return {"refused": second.returncode != 0 and bool(said), "second_bringup_status": second.returncode,
            "second_bringup_said": said, "terminal_highest_setpoint_mbar": highest,
            "inflated_s": rig.vented_after(t0, limit_s)}


FAULTS: dict[str, Callable[[Rig, float], dict]] = {
    "gateway_killed": kill("pressure_command"),
    "gateway_frozen_5s": freeze,
    "watchdog_killed": kill("gateway_watchdog"),
    "supervisor_killed": kill("bringup"),
    "supervisor_hangup": kill("bringup", signal.SIGHUP),
    "setpoint_source_gone": source_gone,
    "clock_switched": clock_switched,
    "bus_silent_3s": bus_silent,
    "second_writer": second_writer,
    "second_suite": second_suite,
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", nargs="+", choices=sorted(FAULTS), help="run these faults only")
    parser.add_argument("--limit", type=float, default=15.0, help="give up on a vent after this long, s")
    args = parser.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    results = {}
    names = list(args.only or FAULTS)
    for i, name in enumerate(progress.track(names, len(names), "fault matrix", "fault")):
        with tempfile.TemporaryDirectory(prefix=f"bha-fault-{name}-") as tmp:
            progress.say(f"# fault {name}")
            rig = Rig(Path(tmp), domain=150 + i)
            try:
                results[name] = FAULTS[name](rig, args.limit)
            finally:
                rig.close()
            logs = Path(tmp) / "logs"
            watchdog_log = logs / "gateway_watchdog.log"
            if watchdog_log.exists():
                results[name]["watchdog_said"] = [line.removeprefix("[gateway_watchdog] ")
                                                  for line in watchdog_log.read_text().splitlines()
                                                  if "venting" in line or "vent done" in line or "INCOMPLETE" in line]
            if results[name]["inflated_s"] is None:  # what the processes said, to see why
                results[name]["logs"] = {f.name: f.read_text().splitlines()[-8:] for f in sorted(logs.glob("*.log"))}
                results[name]["logs"]["bringup"] = (Path(tmp) / "bringup.err").read_text().splitlines()[-8:]
    # The silent bus cannot be vented while silent: its figure is counted from the bus's return.
    inflated = [r.get("vented_after_link_back_s", r["inflated_s"]) for r in results.values()]
    print(json.dumps({
        "benchmark": "fault_matrix",
        "goal_s": 1.5,
        "faults": results,
        "worst_inflated_s": None if None in inflated else max(inflated),
        "all_within_goal": all(v is not None and v <= 1.5 for v in inflated),
    }, indent=2))


if __name__ == "__main__":
    main()
