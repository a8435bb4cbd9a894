"""A client of the vendor's Compact BHA driver, written only from robotino_msgs' three definitions
(BHAReadings, SetBHAPressures, SetCompressorsEnabled) and the vendor's names (bha_readings,
set_bha_pressures, set_compressor_enabled, in the root namespace): no bha_ros import.

    python vendor_bha_client.py PRESSURES_BAR... [--compressors on|off] [--timeout S]

Publishes the pressures once (as a vendor client may), then prints one JSON line per second
of the newest BHAReadings and a last line {"final": ...} once every pressure is within
0.03 bar of the command (exit 0) or after --timeout (exit 1). --compressors calls the service
first. Given another count than 8 it still publishes (the driver must refuse) and prints the
readings for --timeout seconds.
"""
import argparse
import json
import sys
import time

import rclpy
from robotino_msgs.msg import BHAReadings, SetBHAPressures
from robotino_msgs.srv import SetCompressorsEnabled

TOLERANCE_BAR = 0.03


def _fields(msg: BHAReadings) -> dict:
    return {"stamp": msg.stamp.sec + msg.stamp.nanosec * 1e-9, "pressures": list(msg.pressures),
            "pressureSensor": msg.pressureSensor, "stringPots": list(msg.stringPots), "foilPot": msg.foilPot}


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("pressures", type=float, nargs="*")
    p.add_argument("--compressors", choices=("on", "off"))
    p.add_argument("--timeout", type=float, default=30.0)
    args = p.parse_args()
    rclpy.init()
    node = rclpy.create_node("vendor_bha_client")
    latest: list[BHAReadings] = []
    node.create_subscription(BHAReadings, "bha_readings", latest.append, 10)
    pub = node.create_publisher(SetBHAPressures, "set_bha_pressures", 10)
    deadline = time.monotonic() + args.timeout
    while not latest and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    if not latest:
        print(json.dumps({"error": "no bha_readings"}), flush=True)
        return 1
    if args.compressors:
        client = node.create_client(SetCompressorsEnabled, "set_compressor_enabled")
        if not client.wait_for_service(timeout_sec=10.0):
            print(json.dumps({"error": "no set_compressor_enabled"}), flush=True)
            return 1
        future = client.call_async(SetCompressorsEnabled.Request(enable=args.compressors == "on"))
        rclpy.spin_until_future_complete(node, future, timeout_sec=10.0)
        print(json.dumps({"compressors": args.compressors, "replied": future.done()}), flush=True)
    if args.pressures:
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        pub.publish(SetBHAPressures(pressures=args.pressures))
    printed = time.monotonic()
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
        reading = latest[-1]
        reached = len(args.pressures) == 8 and len(reading.pressures) == 8 and all(
            abs(m - c) <= TOLERANCE_BAR for m, c in zip(reading.pressures, args.pressures))
        if reached:
            print(json.dumps({"final": _fields(reading)}), flush=True)
            return 0
        if time.monotonic() - printed >= 1.0:
            printed = time.monotonic()
            print(json.dumps({"reading": _fields(reading)}), flush=True)
    print(json.dumps({"timeout": _fields(latest[-1])}), flush=True)
    return 1 if len(args.pressures) == 8 else 0


if __name__ == "__main__":
    sys.exit(main())
