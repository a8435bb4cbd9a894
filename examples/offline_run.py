"""Offline model use, no ROS graph: step the full model through a pressure programme, write
each step to a bag as the simulator would publish it, and plot the bag.

    python examples/offline_run.py --out out/offline            # 3 s, then plots
    bha bag info out/offline/bag                                  # the bag is an ordinary rosbag2 bag

Files: out/offline/bag/ (MCAP: /bha/arm_state, /bha/tip_pose, /bha/pressure_setpoint) and
out/offline/plots/ (tip_response.png, backbone.png, pressures.png, summary.json with the
tip's dominant period). Replace `pressure_programme` with your own inputs.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from bha_ros.analysis.bag_report import plot_bag
from bha_ros.bag import BagReader, BagWriter, qos_profile
from bha_ros.bag import messages as m
from bha_ros.model.build import build_model
from bha_ros.names import BELLOWS_NAMES

NAMESPACE = "/bha"


def pressure_programme(time_s: float) -> np.ndarray:
    """Pa per bellows (BELLOWS_NAMES order): 0.5 bar on s1_b1 from t = 0 (a step: the arm
    bends towards -x and swings)."""
    return np.array([0.5e5, 0.0, 0.0, 0.0, 0.0, 0.0])


def run(out_dir: Path, duration_s: float, config: str = "config/arm.yaml") -> Path:
    """Simulate `duration_s` seconds, write out_dir/bag, return it."""
    model = build_model(config)
    snap = model.reset()
    topics = {f"{NAMESPACE}/arm_state": m.ARM_STATE, f"{NAMESPACE}/tip_pose": m.POSE_STAMPED,
              f"{NAMESPACE}/pressure_setpoint": m.BELLOWS_PRESSURES}
    bag_path = out_dir / "bag"
    with BagWriter(bag_path) as bag:
        for topic, msgtype in topics.items():
            bag.add_topic(topic, msgtype, [qos_profile()])
        for _ in range(int(round(duration_s / model.dt_s))):
            pressures = pressure_programme(snap.time_s)
            snap = model.step(pressures)
            stamp_ns = int(round(snap.time_s * 1e9))
            for topic, message in (
                    (f"{NAMESPACE}/arm_state", m.arm_state(snap, BELLOWS_NAMES, stamp_ns)),
                    (f"{NAMESPACE}/tip_pose", m.pose_stamped(snap.plate_poses[-1], stamp_ns)),
                    (f"{NAMESPACE}/pressure_setpoint", m.bellows_pressures(BELLOWS_NAMES, pressures, stamp_ns))):
                bag.write(topic, topics[topic], m.serialize(message), stamp_ns)
    return bag_path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/offline"), help="output folder (must not hold a bag)")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated time, s")
    args = parser.parse_args(argv)
    bag_path = run(args.out, args.duration)
    with BagReader(bag_path) as bag:
        written, notes = plot_bag(bag, args.out / "plots", namespace=NAMESPACE)
    for path in written:
        print(path)
    for note in notes:
        print(f"note: {note}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
