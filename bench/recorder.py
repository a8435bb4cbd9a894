"""Recorder throughput, loss and CPU share over DDS (the installed executables), JSON out.

(a) default: simulator + pressure_command running as processes (default parameters), the
    recorder records every topic under /bha for --duration s. A witness node subscribes to
    the simulator's topics too; every message it received, stamped within the span the bag
    covers, that is not in the bag is a lost message (the stamps are unique per topic). The
    nominal count (default rate x window) is reported beside it.
(b) ramp: numbered ArmState (6 bellows x 10 nodes) at increasing total rates, from one
    publisher process per 2 kHz, a fresh recorder per rate, stopped as soon as the last
    message is acknowledged; until the bag misses one: the highest rate without loss.

CPU share is the recorder process's utime+stime (/proc/<pid>/stat) over the wall time of
the measured window, as a fraction of one core.

Usage: python bench/recorder.py [--duration 10] [--model paper|full]
                                [--rates 500 1000 2000 4000 8000 12000] [--ramp-duration 3]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from geometry_msgs.msg import Point, Pose, PoseStamped  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

from bha_msgs.msg import ArmState, BellowsPressures  # noqa: E402
from bha_ros.bag import BagReader  # noqa: E402
from bha_ros.names import BELLOWS_NAMES  # noqa: E402
from ros_harness import NodeProcesses, Probe, node_env, on_disk_counts  # noqa: E402
from waiting import wait_until  # noqa: E402

# Topics the simulator publishes under its namespace, and their default rates, Hz.
SIM_TOPICS = {"/bha/arm_state": ArmState, "/bha/pressure": BellowsPressures, "/bha/tip_pose": PoseStamped,
              "/bha/joint_states": JointState, "/bha/markers": MarkerArray}
SIM_RATES_HZ = {"/bha/arm_state": 100.0, "/bha/pressure": 100.0, "/bha/tip_pose": 100.0,
                "/bha/joint_states": 100.0, "/bha/markers": 20.0}
CLK_TCK = os.sysconf("SC_CLK_TCK")
# Highest rate asked of one ramp publisher process, Hz.
WORKER_RATE_HZ = 2000.0


def cpu_seconds(pid: int) -> float:
    """utime + stime of process `pid`, s."""
    text = Path(f"/proc/{pid}/stat").read_text()
    fields = text[text.rindex(")") + 2:].split()  # fields from no. 3 (state) on
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def stamp_ns(msg) -> int:
    header = msg.markers[0].header if hasattr(msg, "markers") else msg.header
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def default_topics(args, tmp: Path) -> dict:
    nodes = NodeProcesses(args.domain, tmp)
    bag = tmp / "default"
    nodes.run("simulator", "-p", f"model:={args.model}")
    nodes.run("pressure_command")
    witness = Probe(args.domain)
    for topic, kind in SIM_TOPICS.items():
        witness.subscribe(kind, topic, depth=1000)
    try:
        wait_until(lambda: all(witness.messages(t) for t in SIM_TOPICS), 60, "simulator publishing")
        recorder = nodes.run("recorder", "-p", f"output:={bag}")
        wait_until(lambda: set(SIM_TOPICS) <= set(on_disk_counts(bag)), 30,
                   "every simulator topic in the bag", period_s=0.2)
        cpu0, wall0, t0_ns = cpu_seconds(recorder.pid), time.monotonic(), time.time_ns()
        time.sleep(args.duration)  # the measured window
        cpu1, wall1, t1_ns = cpu_seconds(recorder.pid), time.monotonic(), time.time_ns()
        load = os.getloadavg()
        code = nodes.stop_node("recorder")
        seen = {t: {stamp_ns(m) for m in witness.messages(t)} for t in SIM_TOPICS}
    finally:
        witness.close()
        nodes.stop()
    if code != 0:
        raise SystemExit(f"recorder exited {code}: {nodes.log('recorder')}")
    wall = wall1 - wall0
    per_topic: dict[str, dict] = {}
    with BagReader(bag) as reader:
        stamps: dict[str, set[int]] = {}
        for message in reader.messages():
            entry = per_topic.setdefault(message.topic, {"recorded_in_window": 0, "payload_bytes": 0})
            if t0_ns <= message.log_time_ns < t1_ns:
                entry["recorded_in_window"] += 1
                entry["payload_bytes"] += len(message.data)
            if message.topic in SIM_TOPICS:
                stamps.setdefault(message.topic, set()).add(stamp_ns(reader.deserialize(message)))
        bag_bytes = sum(f.stat().st_size for f in reader.storage_files)
    for topic, recorded in stamps.items():
        # Lost: what the witness received, stamped within the bag's span, that the bag lacks.
        span = [s for s in seen[topic] if min(recorded) <= s <= max(recorded)]
        per_topic[topic]["nominal_in_window"] = round(SIM_RATES_HZ[topic] * wall)
        per_topic[topic]["witnessed_in_bag_span"] = len(span)
        per_topic[topic]["lost"] = len(set(span) - recorded)
    messages = sum(t["recorded_in_window"] for t in per_topic.values())
    payload = sum(t["payload_bytes"] for t in per_topic.values())
    return {
        "model": args.model,
        "window_s": round(wall, 3),
        "topics": per_topic,
        "messages_per_s": round(messages / wall, 1),
        "payload_MB_per_s": round(payload / wall / 1e6, 4),
        "bag_bytes": bag_bytes,
        "lost": sum(t.get("lost", 0) for t in per_topic.values()),
        "recorder_cpu_share_of_one_core": round((cpu1 - cpu0) / wall, 4),
        "load_average_1min_at_end": round(load[0], 2),
    }


def _arm_state() -> ArmState:
    n = 10 * len(BELLOWS_NAMES)
    return ArmState(
        bellows_names=list(BELLOWS_NAMES), pressures=[50000.0] * 6, bellows_lengths=[0.2] * 6,
        node_counts=[10] * 6, node_positions=[Point(x=0.001 * k, y=0.0, z=0.01 * k) for k in range(n)],
        plate_poses=[Pose(), Pose()])


def publisher_worker(topic: str, rate_hz: float, count: int) -> int:
    """One ramp publisher process: 'ready' once the recorder subscribed, waits for a line
    on stdin, publishes `count` numbered ArmState at `rate_hz`, prints its result as JSON."""
    import rclpy
    from rclpy.duration import Duration
    from rclpy.serialization import serialize_message

    rclpy.init()
    node = rclpy.create_node("ramp_publisher_" + topic.rsplit("_", 1)[-1])
    pub = node.create_publisher(ArmState, topic, 10)
    wait_until(lambda: pub.get_subscription_count() > 0, 30, f"recorder to subscribe to {topic}")
    print("ready", flush=True)
    sys.stdin.readline()
    msg = _arm_state()
    t0 = time.monotonic()
    for i in range(count):
        delay = t0 + i / rate_hz - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        msg.header.frame_id = str(i)  # serialized at publish: one object serves all
        pub.publish(msg)
    publish_s = time.monotonic() - t0
    # Reliable: acknowledged = in the recorder's reader (delivered, maybe not yet written).
    acked = pub.wait_for_all_acked(Duration(seconds=10))
    print(json.dumps({"sent": count, "publish_s": publish_s, "acked": acked,
                      "message_bytes": len(serialize_message(msg))}), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


def ramp_stage(args, tmp: Path, rate_hz: float) -> dict:
    """The recorder against `rate_hz` ArmState/s in total, from as many publisher processes
    as needed (at most WORKER_RATE_HZ each: one Python publisher tops out near 4 kHz here).
    The recorder is stopped as soon as every publisher is acknowledged, so a recorder that
    runs more than its drain time (1 s) behind loses messages and that counts as loss."""
    workers = max(1, math.ceil(rate_hz / WORKER_RATE_HZ))
    count = int(rate_hz / workers * args.ramp_duration)
    nodes = NodeProcesses(args.domain, tmp)
    name = f"recorder_{int(rate_hz)}"
    bag = tmp / f"ramp_{int(rate_hz)}"
    recorder = nodes.run("recorder", "-p", f"output:={bag}", name=name)
    procs = [subprocess.Popen(
        [sys.executable, __file__, "--worker", f"/bha/ramp_{k}", str(rate_hz / workers), str(count)],
        env=node_env(args.domain), stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        for k in range(workers)]
    try:
        for proc in procs:
            if proc.stdout.readline().strip() != "ready":
                raise SystemExit(f"a ramp publisher did not come up (exit {proc.wait()})")
        cpu0, t0 = cpu_seconds(recorder.pid), time.monotonic()
        for proc in procs:
            proc.stdin.write("go\n")
            proc.stdin.flush()
        results = [json.loads(proc.stdout.readline()) for proc in procs]
        cpu1, t1 = cpu_seconds(recorder.pid), time.monotonic()
        code = nodes.stop_node(name)
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
            proc.wait()
        nodes.stop()
    if code != 0:
        raise SystemExit(f"recorder exited {code}: {nodes.log(name)}")
    recorded, in_order = 0, True
    with BagReader(bag) as reader:
        for topic in reader.topics:
            seqs = [int(reader.deserialize(m).header.frame_id) for m in reader.messages([topic])]
            recorded += len(set(seqs))
            in_order = in_order and seqs == sorted(seqs)
    published = sum(r["sent"] for r in results)
    publish_s = max(r["publish_s"] for r in results)
    size = results[0]["message_bytes"]
    return {
        "target_rate_hz": rate_hz,
        "publishers": workers,
        "achieved_publish_rate_hz": round(published / publish_s, 1),
        "published": published,
        "all_acknowledged": all(r["acked"] for r in results),
        "recorded": recorded,
        "lost": published - recorded,
        "in_order": in_order,
        "message_bytes": size,
        "MB_per_s": round(published * size / publish_s / 1e6, 3),
        "recorder_cpu_share_of_one_core": round((cpu1 - cpu0) / (t1 - t0), 4),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="default-topics window, s")
    ap.add_argument("--model", default="full", choices=("paper", "full"), help="simulator model for (a)")
    ap.add_argument("--rates", type=float, nargs="+", default=[500, 1000, 2000, 4000, 8000, 12000],
                    help="ramp rates (total over all publishers), Hz")
    ap.add_argument("--ramp-duration", type=float, default=3.0, help="publishing time per ramp rate, s")
    ap.add_argument("--skip-default", action="store_true", help="only the ramp")
    ap.add_argument("--domain", type=int, default=150 + os.getpid() % 50)
    ap.add_argument("--worker", nargs=3, metavar=("TOPIC", "RATE_HZ", "COUNT"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        topic, rate, count = args.worker
        return publisher_worker(topic, float(rate), int(count))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    result: dict = {"benchmark": "recorder"}
    with tempfile.TemporaryDirectory() as tmp:
        if not args.skip_default:
            result["default_topics"] = default_topics(args, Path(tmp))
        stages = []
        for rate in args.rates:
            stages.append(ramp_stage(args, Path(tmp), rate))
            if stages[-1]["lost"]:
                break
        clean = [s for s in stages if not s["lost"]]
        best = max(clean, key=lambda s: s["achieved_publish_rate_hz"]) if clean else None
        result["ramp"] = {
            "stages": stages,
            "highest_rate_without_loss_msgs_per_s": best["achieved_publish_rate_hz"] if best else 0.0,
            "highest_rate_without_loss_MB_per_s": best["MB_per_s"] if best else 0.0,
            "loss_seen": any(s["lost"] for s in stages),
        }
    result.update({"python": platform.python_version(), "cpus": os.cpu_count(),
                   "rmw": os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")})
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
