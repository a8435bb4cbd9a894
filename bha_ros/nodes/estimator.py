"""estimator node: tip pose and section shapes from the string pots (and pressures).

Subscribes `string_pots` (StringPotReadings, from any pot driver or the simulator) and,
unless `pressure_topic` is empty, measured pressures (BellowsPressures); publishes
`tip_estimate` (geometry_msgs/PoseWithCovarianceStamped), `plate_estimates`
(geometry_msgs/PoseArray, each section's end plate) and `/diagnostics` (the arcs of both
sections). The method is in bha_ros.estimation: constant curvature from the filtered
lengths, corrected by the full model's deviation from it at the measured pressures, or,
without (recent) pressures, at the pressures that explain the filtered lengths (the
correction's solves run in a worker thread, at most `correction_rate` times a second, so a
reading is never held up by them: each uses the latest correction). Only the newest reading of each input is kept (queue
depth 1): on a loaded machine stale readings are dropped, not queued into the loop's lag.
"""
from __future__ import annotations

import threading
import time
from collections.abc import Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseArray, PoseWithCovarianceStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.time import Time
from std_msgs.msg import Header

from bha_msgs.msg import BellowsPressures, StringPotReadings
from bha_ros.channels import bellows_values
from bha_ros.errors import BhaError
from bha_ros.estimation.estimator import EstimatorConfig, PressureAidedFilter, ShapeEstimate, estimate
from bha_ros.estimation.model_correction import ModelCorrection, PlateCorrection
from bha_ros.log_throttle import LogThrottle
from bha_ros.model.build import build_model
from bha_ros.model.full.model import FullArmModel
from bha_ros.names import DEFAULT_NAMESPACE
from bha_ros.nodes import convert
from bha_ros.nodes.parameters import ParamSpec, declare_all
from bha_ros.nodes.runner import run_node
from bha_ros.sensors.calibration_file import load_pot_calibration
from bha_ros.share import model_config_path, share_config

PARAMS = (
    ParamSpec("model_config", "", "Full model config for the correction; empty = share/bha_ros/config/arm.yaml",
              read_only=True),
    ParamSpec("pot_calibration", "", "Pot calibration YAML (bha calibrate-pots); empty = share/bha_ros/config/"
              "string_pots.yaml", read_only=True),
    ParamSpec("use_raw_counts", False, "Apply pot_calibration to raw_counts instead of the driver's lengths",
              read_only=True),
    ParamSpec("pressure_topic", "pressure", "Measured pressures for the model correction; empty = none "
              "(then length_correction)", read_only=True),
    ParamSpec("correction", True, "Apply the full model's correction when pressures are available",
              read_only=True),
    ParamSpec("correction_rate", 50.0, "Largest rate of the correction's static solves, Hz", minimum=0.1,
              maximum=100.0, read_only=True),
    ParamSpec("correction_tolerance", 100.0, "Pressure change that triggers a new correction, Pa", minimum=0.0,
              maximum=1.5e5, read_only=True),
    ParamSpec("length_correction", True, "Without pressures: correct at the pressures that explain the "
              "filtered lengths (else constant curvature only)", read_only=True),
    ParamSpec("length_tolerance", 5e-4, "Without pressures: filtered-length change that triggers a new "
              "correction, m (a pot count is about 1.6 mm)", minimum=0.0, maximum=0.1, read_only=True),
    ParamSpec("filter", 0.1, "Time constant of the low-pass on the measured lengths without pressures, s",
              minimum=0.0, maximum=5.0, read_only=True),
    ParamSpec("residual_filter", 0.5, "With pressures: time constant of the low-pass on measured minus model "
              "lengths, s", minimum=0.0, maximum=10.0, read_only=True),
    ParamSpec("pot_noise", 0.5, "Pot noise standard deviation for the covariance, ADC counts", minimum=0.0,
              maximum=100.0, read_only=True),
    ParamSpec("method_error", 0.0015, "Standard deviation floor of the method's position error, m "
              "(docs/validation.md)", minimum=0.0, maximum=1.0, read_only=True),
    ParamSpec("method_error_angle", 0.01, "Standard deviation floor of the method's angle error, rad",
              minimum=0.0, maximum=3.2, read_only=True),
    ParamSpec("pressure_timeout", 1.0, "Pressures older than this no longer correct the estimate, s",
              minimum=0.01, maximum=60.0),
    ParamSpec("frame_id", "bha_base", "Frame of the published poses", read_only=True),
)


class EstimatorNode(Node):
    def __init__(self) -> None:
        super().__init__("estimator", namespace=DEFAULT_NAMESPACE)
        self.p = declare_all(self, PARAMS)
        model = build_model(model_config_path("full", self.p["model_config"]))
        if not isinstance(model, FullArmModel):
            raise BhaError("parameter model_config: the estimator needs a `model: full` config")
        self.names = tuple(model.bellows_names)
        self.calibration = load_pot_calibration(self.p["pot_calibration"] or share_config("string_pots.yaml"))
        offsets = (float(model.params.bellows_offset_m[0]), float(model.params.bellows_offset_m[1]))
        self.filter = PressureAidedFilter(self.p["filter"], self.p["residual_filter"])
        raw_std = np.sqrt(self.p["pot_noise"] ** 2 + 1.0 / 12.0) * self.calibration.metres_per_count
        self.raw_std_m = raw_std
        self.offsets = offsets
        self.correction_model = ModelCorrection(model, offsets) if self.p["correction"] else None
        self.correction: PlateCorrection | None = None  # the worker's latest (under _lock)
        self.length_correction: PlateCorrection | None = None  # without pressures (under _lock)
        self.pressures: np.ndarray | None = None
        self.filtered_lengths: np.ndarray | None = None  # for the length correction (under _lock)
        self.pressure_time: Time | None = None
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._worker = threading.Thread(target=self._correction_worker, name="estimator-correction", daemon=True)
        self.last_estimate: ShapeEstimate | None = None
        self.last_period_s = 0.05
        self.last_time_s: float | None = None
        self.counts = {"readings": 0, "rejected": 0, "corrections": 0, "length_corrections": 0,
                       "correction_failures": 0}
        self.status = (DiagnosticStatus.WARN, "waiting for string_pots")
        self.warnings = LogThrottle(self.get_logger().warning)  # counts are on /diagnostics
        qos = QoSProfile(depth=10)
        newest = QoSProfile(depth=1)
        self.pub_tip = self.create_publisher(PoseWithCovarianceStamped, "tip_estimate", qos)
        self.pub_plates = self.create_publisher(PoseArray, "plate_estimates", qos)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", qos)
        self.create_subscription(StringPotReadings, "string_pots", self._on_pots, newest)
        if self.p["pressure_topic"]:
            self.create_subscription(BellowsPressures, self.p["pressure_topic"], self._on_pressures, newest)
        if self.correction_model is not None:
            self._worker.start()
        self.create_timer(1.0, self._publish_diagnostics)

    # --- inputs ------------------------------------------------------------------------
    def _reject(self, reason: str, what: str) -> None:
        self.counts["rejected"] += 1
        self.warnings.warn(reason, what)

    def _on_pressures(self, msg: BellowsPressures) -> None:
        # The bellows' pressures; rotation and gripper, where the message has them, are not used.
        try:
            p = bellows_values(list(msg.names), list(msg.pressures))
        except ValueError as exc:
            return self._reject("pressure names", f"{self.p['pressure_topic']}: {exc}")
        if not np.all(np.isfinite(p)):
            return self._reject("pressure not finite",
                                f"{self.p['pressure_topic']}: non-finite pressure {p.tolist()}")
        # A read-back can be a few mbar outside the model's range (noise); the model needs it inside.
        with self._lock:
            self.pressures = np.clip(p, 0.0, self.correction_model.model.params.max_pressure_pa
                                     if self.correction_model else np.inf)
        self.pressure_time = self.get_clock().now()
        self._wake.set()

    def _lengths(self, msg: StringPotReadings) -> np.ndarray | None:
        names = list(msg.names)
        if sorted(names) != sorted(self.names):
            self._reject("pot names", f"string_pots: need pots {self.names}, got {names}")
            return None
        use_counts = self.p["use_raw_counts"] or not msg.lengths
        values = msg.raw_counts if use_counts else msg.lengths
        if len(values) != len(names):
            self._reject("pot count", f"string_pots: {len(names)} names but {len(values)} "
                                      f"{'raw_counts' if use_counts else 'lengths'}")
            return None
        by_name = dict(zip(names, values))
        v = np.array([by_name[n] for n in self.names], float)
        lengths = self.calibration.lengths_m(v) if use_counts else v
        if not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
            self._reject("pot lengths",
                         f"string_pots: lengths {np.round(lengths, 4).tolist()} m not usable (must be > 0)")
            return None
        return lengths

    def _on_pots(self, msg: StringPotReadings) -> None:
        lengths = self._lengths(msg)
        if lengths is None:
            return
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if self.last_time_s is not None and t > self.last_time_s:
            self.last_period_s = t - self.last_time_s
        self.last_time_s = t
        self.counts["readings"] += 1
        correction, from_pressures = self._current_correction()
        filtered = self.filter.update(t, lengths, correction.lengths_m if from_pressures and correction else None)
        if not from_pressures and self.correction_model is not None and self.p["length_correction"]:
            with self._lock:
                self.filtered_lengths = filtered
            self._wake.set()
        std = self.raw_std_m * self.filter.std_factor(self.last_period_s)
        config = EstimatorConfig(self.offsets, std, self.p["method_error"], self.p["method_error_angle"])
        est = estimate(filtered, config, correction)
        self.last_estimate = est
        header = Header(stamp=msg.header.stamp, frame_id=self.p["frame_id"])
        out = PoseWithCovarianceStamped(header=header)
        out.pose.pose = convert.pose_from_array(est.plate_poses[-1])
        out.pose.covariance = [float(v) for v in est.tip_covariance.reshape(-1)]
        self.pub_tip.publish(out)
        self.pub_plates.publish(PoseArray(header=header, poses=[convert.pose_from_array(p) for p in est.plate_poses]))
        how = ("model-corrected constant curvature" if from_pressures else
               "model-corrected constant curvature (pressures inferred from the lengths)")
        self.status = (DiagnosticStatus.OK, how if est.corrected else "constant curvature (no correction yet)")

    def _pressures_fresh(self) -> bool:
        return self.pressure_time is not None and (
            (self.get_clock().now() - self.pressure_time).nanoseconds * 1e-9 <= self.p["pressure_timeout"])

    def _current_correction(self) -> tuple[PlateCorrection | None, bool]:
        """The latest correction (None: none yet or correction off) and whether it is from
        measured pressures (else from the lengths)."""
        if self.correction_model is None:
            return None, False
        fresh = self._pressures_fresh()
        with self._lock:
            if fresh:
                return self.correction, True
            return (self.length_correction if self.p["length_correction"] else None), False

    def _next_correction(self, correction_model: ModelCorrection) -> tuple[str, PlateCorrection] | None:
        """One solve if the inputs moved beyond their tolerance: ("corrections" or
        "length_corrections", result), else None."""
        fresh = self._pressures_fresh()
        with self._lock:
            p, last = self.pressures, self.correction
            lengths, last_l = self.filtered_lengths, self.length_correction
        if fresh and p is not None:
            if last is not None and np.max(np.abs(p - last.pressures_pa)) <= self.p["correction_tolerance"]:
                return None
            return "corrections", correction_model.at(p)
        if lengths is None or not self.p["length_correction"]:
            return None
        if last_l is not None and np.max(np.abs(lengths - last_l.lengths_m)) <= self.p["length_tolerance"]:
            return None
        start = None if last_l is None else last_l.pressures_pa
        return "length_corrections", correction_model.from_lengths(lengths, start)

    def _correction_worker(self) -> None:
        """Static solves at the newest pressures (or lengths), off the callbacks' thread."""
        period = 1.0 / self.p["correction_rate"]
        correction_model = self.correction_model
        if correction_model is None:  # started only with the correction on
            return
        while not self._stop.is_set():
            if not self._wake.wait(0.2):
                continue
            self._wake.clear()
            started = time.monotonic()
            try:
                solved = self._next_correction(correction_model)
            except BhaError as exc:
                self.counts["correction_failures"] += 1
                self.warnings.warn("correction failed", f"model correction failed, keeping the last one: {exc}")
                solved = None
            if solved is None:
                continue
            kind, result = solved
            with self._lock:
                if kind == "corrections":
                    self.correction = result
                else:
                    self.length_correction = result
            self.counts[kind] += 1
            self._stop.wait(max(0.0, period - (time.monotonic() - started)))

    def close(self) -> None:
        self._stop.set()
        if self._worker.is_alive():
            self._worker.join(5.0)

    def _publish_diagnostics(self) -> None:
        self.warnings.flush()
        level, message = self.status
        st = DiagnosticStatus(level=level, name=f"{self.get_namespace().rstrip('/')}/estimator", message=message)
        st.values = [KeyValue(key=k, value=str(v)) for k, v in self.counts.items()]
        if self.last_estimate is not None:
            for s, arc in enumerate(self.last_estimate.arcs, 1):
                st.values += [KeyValue(key=f"section{s}_length_m", value=f"{arc.length_m:.5f}"),
                              KeyValue(key=f"section{s}_curvature_1_m", value=f"{arc.curvature_1_m:.4f}"),
                              KeyValue(key=f"section{s}_bending_plane_rad", value=f"{arc.plane_rad:.4f}")]
        self.pub_diag.publish(DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()), status=[st]))


def main(args: Sequence[str] | None = None) -> int:
    return run_node("estimator", EstimatorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
