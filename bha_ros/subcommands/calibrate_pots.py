"""`bha calibrate-pots`: calibrate the string pots on the arm (or the simulated arm).

1. Vents the arm through the gateway's `vent` service and waits until the measured
   pressures are below `--vented-mbar`; refuses (writes nothing) while any bellows stays
   pressurised.
2. Records `--samples` pot readings at rest: V0 per pot, against L_rest (--rest-lengths,
   measured by hand, or the current calibration file's).
3. Gain: the pot's travel specification (--travel-mm-per-volt), or a second reference:
   the user inflates the arm, measures the six lengths and passes them with
   --reference-lengths; the command then records the pots there (it prompts first).
4. Writes the calibration file the estimator reads (--out; parameter pot_calibration).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from bha_ros.errors import BhaError
from bha_ros.names import BELLOWS_NAMES

if TYPE_CHECKING:  # rclpy is imported only when the command runs
    from rclpy.client import Client

def register(subparsers) -> None:
    p = subparsers.add_parser("calibrate-pots", help="calibrate the string pots (vents the arm first)",
                              description=__doc__.split("\n\n")[0] + " Needs pressure_command and a pot driver "
                              "(or the simulator) running.")
    p.add_argument("--out", type=Path, required=True, help="calibration file to write (YAML)")
    p.add_argument("--base", type=Path, help="calibration file for ADC and defaults (default: the installed "
                   "config/string_pots.yaml)")
    p.add_argument("--rest-lengths", type=float, nargs=6, metavar="MM",
                   help="bellows lengths at rest, mm, order " + " ".join(BELLOWS_NAMES) + " (default: the base file's)")
    gain = p.add_mutually_exclusive_group(required=True)
    gain.add_argument("--travel-mm-per-volt", type=float, metavar="G",
                      help="gain from the pot's travel specification, mm per volt (e.g. 328.9 = 500 mm / 1.52 V)")
    gain.add_argument("--reference-lengths", type=float, nargs=6, metavar="MM",
                      help="a second measured length of each bellows, mm; you are asked to inflate the arm there")
    p.add_argument("--samples", type=int, default=40, help="pot readings averaged per position (default 40)")
    p.add_argument("--vented-mbar", type=float, default=10.0, help="vented when every pressure is below this")
    p.add_argument("--timeout", type=float, default=20.0, help="seconds to wait for venting and readings")
    p.add_argument("--wait", type=float, default=10.0, metavar="S",
                   help="seconds to wait for pressure_command's vent service to appear (default 10)")
    p.add_argument("--namespace", default="bha")
    p.add_argument("--yes", action="store_true", help="do not prompt before the reference reading (scripts)")
    p.set_defaults(handler=_calibrate)


def _check(args) -> None:
    for name in ("rest_lengths", "reference_lengths"):
        values = getattr(args, name)
        if values is not None:
            for i, v in enumerate(values):
                if not (np.isfinite(v) and v > 0):
                    raise BhaError(f"--{name.replace('_', '-')} value {i + 1} ({BELLOWS_NAMES[i]}): {v} not allowed: "
                                   "must be a length > 0 in mm")
    travel = args.travel_mm_per_volt
    if travel is not None and not (np.isfinite(travel) and travel > 0):
        raise BhaError(f"--travel-mm-per-volt: {args.travel_mm_per_volt} not allowed: must be > 0")
    if args.samples < 1:
        raise BhaError(f"--samples: {args.samples} not allowed: must be >= 1")
    for name in ("timeout", "wait"):
        value = getattr(args, name)
        if not (np.isfinite(value) and value > 0):
            raise BhaError(f"--{name}: {value} not allowed: must be a number of seconds > 0")
    if args.out.exists() and args.out.is_dir():
        raise BhaError(f"--out: {args.out} is a directory")


def _calibrate(args) -> int:
    _check(args)
    from bha_ros.sensors.calibration_file import load_pot_calibration, write_pot_calibration
    from bha_ros.sensors.pot_calibration import calibrate, mean_counts
    from bha_ros.share import share_config

    base_path = args.base or share_config("string_pots.yaml")
    base = load_pot_calibration(base_path)
    rest_length = (np.array(args.rest_lengths) * 1e-3 if args.rest_lengths else base.rest_length_m)
    with _Arm(args.namespace) as arm:
        arm.vent_and_wait(args.vented_mbar, args.timeout, args.wait)
        rest = mean_counts(arm.readings(args.samples, args.timeout), base.names)
        print(f"rest counts: {np.round(rest, 1).tolist()}", file=sys.stderr)
        if args.reference_lengths is not None:
            if not args.yes:
                input("Inflate the arm to the reference pose you measured, then press Enter: ")
            ref = mean_counts(arm.readings(args.samples, args.timeout), base.names)
            cal = calibrate(base, rest, rest_length, reference_counts=ref,
                            reference_length_m=np.array(args.reference_lengths) * 1e-3)
            gain_source = "bha calibrate-pots: second reference length measured by the user"
        else:
            cal = calibrate(base, rest, rest_length, gain_m_per_v=args.travel_mm_per_volt * 1e-3)
            gain_source = f"bha calibrate-pots: pot travel specification {args.travel_mm_per_volt:g} mm/V"
    rest_source = ("bha calibrate-pots: measured by hand at rest" if args.rest_lengths
                   else f"bha calibrate-pots: from {base_path}")
    write_pot_calibration(args.out, cal, {"rest_length": rest_source, "rest_volts":
                                          f"bha calibrate-pots: mean of {args.samples} readings, arm vented",
                                          "gain": gain_source},
                          f"String-pot calibration written by bha calibrate-pots on "
                          f"{time.strftime('%Y-%m-%d %H:%M:%S')}.\nL = rest_length + (V - rest_volts) * gain, "
                          f"V = counts * full_scale / max_counts. Estimator: pot_calibration:={args.out}")
    print(f"calibration written to {args.out}", file=sys.stderr)
    return 0


class _Arm:
    """The ROS side: the gateway's vent service, the measured pressures, the pots."""

    def __init__(self, namespace: str) -> None:
        self.ns = "/" + namespace.strip("/")

    def __enter__(self) -> _Arm:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from std_srvs.srv import Trigger

        from bha_msgs.msg import BellowsPressures, StringPotReadings

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("bha_calibrate_pots", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.pressure: tuple[float, dict[str, float]] | None = None  # (monotonic s, Pa by bellows)
        self.pots: list[dict[str, int]] = []
        self.node.create_subscription(BellowsPressures, f"{self.ns}/pressure", self._on_pressure, 10)
        self.node.create_subscription(StringPotReadings, f"{self.ns}/string_pots", self._on_pots, 50)
        self.vent: Client[Any, Any] = self.node.create_client(Trigger, f"{self.ns}/pressure_command/vent")
        self.trigger = Trigger
        return self

    def __exit__(self, *exc) -> None:
        self.node.destroy_node()
        self.executor.shutdown()
        self.rclpy.shutdown(context=self.context)

    def _on_pressure(self, msg) -> None:
        names = list(msg.names) or list(BELLOWS_NAMES)
        self.pressure = (time.monotonic(), dict(zip(names, msg.pressures)))

    def _on_pots(self, msg) -> None:
        self.pots.append(dict(zip(msg.names, msg.raw_counts)))

    def _spin_until(self, condition, timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                raise BhaError(f"calibrate-pots: timed out after {timeout_s:g} s waiting for {what}; nothing written")
            self.executor.spin_once(timeout_sec=0.02)

    def vent_and_wait(self, vented_mbar: float, timeout_s: float, wait_s: float) -> None:
        """Vent through pressure_command (its service found within wait_s: discovery, apart
        from the venting's own timeout_s) and wait for every measured pressure to fall below
        vented_mbar."""
        if not self.vent.wait_for_service(timeout_sec=wait_s):
            raise BhaError(f"calibrate-pots: no {self.ns}/pressure_command/vent service after {wait_s:g} s "
                           "(is pressure_command running?); nothing written")
        future = self.vent.call_async(self.trigger.Request())
        self._spin_until(future.done, timeout_s, "the vent service")
        result = future.result()
        if result is None or not result.success:
            why = "no answer" if result is None else result.message
            raise BhaError(f"calibrate-pots: vent refused: {why}; nothing written")
        vented_at = time.monotonic()

        def vented() -> bool:
            if self.pressure is None or self.pressure[0] < vented_at:
                return False
            return max(self.pressure[1].values()) < vented_mbar * 100.0

        try:
            self._spin_until(vented, timeout_s, f"every measured pressure below {vented_mbar:g} mbar")
        except BhaError:
            if self.pressure is None:
                raise BhaError(f"calibrate-pots: no measured pressures on {self.ns}/pressure; refusing to run "
                               "without knowing the arm is vented; nothing written") from None
            worst = max(self.pressure[1].items(), key=lambda kv: kv[1])
            raise BhaError(f"calibrate-pots: the arm is still pressurised ({worst[0]} at {worst[1] / 100:.0f} mbar "
                           f"after venting for {timeout_s:g} s); refusing to calibrate; nothing written") from None

    def readings(self, samples: int, timeout_s: float) -> np.ndarray:
        self.pots.clear()
        self._spin_until(lambda: len(self.pots) >= samples, timeout_s, f"{samples} string_pots readings")
        for reading in self.pots:
            if sorted(reading) != sorted(BELLOWS_NAMES):
                raise BhaError(f"calibrate-pots: string_pots has pots {sorted(reading)}, need {list(BELLOWS_NAMES)}")
        return np.array([[r[n] for n in BELLOWS_NAMES] for r in self.pots[:samples]], float)
