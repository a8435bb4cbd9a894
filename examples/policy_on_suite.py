"""Run a policy file on the whole suite (`bha bringup --policy`) and print its per-target errors.

    python examples/policy_on_suite.py reach_ppo.npz                         # simulator
    python examples/policy_on_suite.py reach_ppo.npz --backend can           # CAN backend, virtual arm

Starts `bha bringup --policy FILE` (with --backend can: `--virtual-arm`, the simulator as the
valve terminal on a loopback CAN bus) in this shell's ROS_DOMAIN_ID, sends --targets seeded
reachable targets on /bha/tip_target (static tips of the model at pressures in 0..1 bar, as
the demo's), waits --settle seconds after each and prints JSON: per target the distance of
the true tip (the simulator's tip_pose) and of the estimate (tip_estimate) from it, then
stops the suite with Ctrl-C's signal. Wall-clock time: on a loaded machine the suite runs
late, as on a real one.
"""
from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bha_ros.model.build import build_model  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("policy", type=Path)
    ap.add_argument("--backend", choices=("sim", "can"), default="sim")
    ap.add_argument("--targets", type=int, default=5)
    ap.add_argument("--settle", type=float, default=4.0, help="seconds after each target (default 4)")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--log-dir", type=Path, help="the nodes' logs")
    a = ap.parse_args()
    import rclpy
    from geometry_msgs.msg import PointStamped, PoseStamped, PoseWithCovarianceStamped

    from bha_ros.nodes.target_frames import TIP_TARGET_QOS

    plant = build_model(ROOT / "config/arm.yaml")
    rng = np.random.default_rng(a.seed)
    targets = [plant.static(rng.uniform(0.0, 1.0e5, 6)).tip_position_m.copy() for _ in range(a.targets)]
    cmd = [sys.executable, "-m", "bha_ros", "bringup", "--policy", str(a.policy.resolve())]
    if a.backend == "can":
        cmd += ["--backend", "can", "--virtual-arm"]
    if a.log_dir:
        cmd += ["--log-dir", str(a.log_dir)]
    suite = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    latest: dict[str, np.ndarray] = {}
    rclpy.init()
    node = rclpy.create_node("policy_on_suite")

    def keep(name):
        return lambda m: latest.__setitem__(name, np.array([m.x, m.y, m.z]))

    node.create_subscription(PoseStamped, "/bha/tip_pose", lambda m: keep("truth")(m.pose.position), 10)
    node.create_subscription(PoseWithCovarianceStamped, "/bha/tip_estimate",
                             lambda m: keep("estimate")(m.pose.pose.position), 10)
    pub = node.create_publisher(PointStamped, "/bha/tip_target", TIP_TARGET_QOS)
    spin = threading.Thread(target=rclpy.spin, args=(node,), daemon=True)
    spin.start()
    rows = []
    try:
        deadline = time.monotonic() + 120
        while not ({"truth", "estimate"} <= set(latest) and pub.get_subscription_count() > 0):
            if time.monotonic() > deadline or suite.poll() is not None:
                raise SystemExit(f"policy_on_suite: the suite did not come up ({suite.poll()})")
            time.sleep(0.2)
        for target in targets:
            start = float(np.linalg.norm(latest["truth"] - target))
            msg = PointStamped()
            msg.header.frame_id = "bha_base"
            msg.point.x, msg.point.y, msg.point.z = (float(v) for v in target)
            pub.publish(msg)
            time.sleep(a.settle)
            rows.append({"target_m": np.round(target, 4).tolist(), "start_mm": round(start * 1e3, 1),
                         "true_tip_error_mm": round(float(np.linalg.norm(latest["truth"] - target)) * 1e3, 1),
                         "estimate_error_mm": round(float(np.linalg.norm(latest["estimate"] - target)) * 1e3, 1)})
    finally:
        suite.send_signal(signal.SIGINT)
        _, err = suite.communicate(timeout=60)
        node.destroy_node()
        rclpy.shutdown()
    errors = [r["true_tip_error_mm"] for r in rows]
    print(json.dumps({"policy": str(a.policy), "backend": a.backend, "settle_s": a.settle, "targets": rows,
                      "true_tip_error_mm": {"median": float(np.median(errors)), "max": float(np.max(errors))},
                      "suite_exit": suite.returncode}, indent=1))
    return 0 if suite.returncode == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
