"""The tip loop in one process, with the hardware's sample rates and delays, on simulated time.

What runs over DDS (simulator, pressure_command, estimator, controller), as plain calls on
one clock, so the control law can be tested deterministically with every delay the real arm
has and none that only this machine's load adds:

    controller (rate_hz, on the latest estimate, seen `estimate_latency_s` late)
      -> gateway slew limiter (gateway_rate_hz)
      -> valves (first-order lag + rate limit, every model step)
      -> plant (full model, one step per dt)
      -> pots (pot spec: rate, counts, noise) and pressure read-back (rate, mbar, delay)
      -> estimator (pressure-aided length filter, model correction at the read-back,
         constant curvature) -> controller.

The estimator's correction is solved at once when a read-back arrives (the node solves it
in a worker thread, normally within one pot period); `estimate_latency_s` adds the computing
time of a loaded machine where it matters: between the pot reading and the controller.
"""
from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from bha_ros.command.slew import DEFAULT_SLEW_RATE_PA_PER_S, SlewLimiter
from bha_ros.control.model_adapter import ArmTipModel
from bha_ros.control.tip_controller import ESTIMATE_FILTER_S, ControllerGains, TipController
from bha_ros.estimation.estimator import EstimatorConfig, PressureAidedFilter, estimate
from bha_ros.estimation.model_correction import ModelCorrection, PlateCorrection
from bha_ros.model.full.model import FullArmModel
from bha_ros.model.interface import ArmModel
from bha_ros.model.valves import ValveModel
from bha_ros.sensors.pressure_readback import PressureReadback, PressureReadbackSpec
from bha_ros.sensors.string_pots import PotCalibration, PotSensorSpec, StringPots


@dataclass(frozen=True)
class LoopTiming:
    """Rates (Hz) and delays (s) in the loop; defaults are the nodes' and the sensors'."""

    controller_rate_hz: float = 50.0
    gateway_rate_hz: float = 100.0
    slew_rate_pa_per_s: float = DEFAULT_SLEW_RATE_PA_PER_S
    valve_time_constant_s: float = 0.05
    valve_rate_limit_pa_per_s: float = 1.5e6
    pots: PotSensorSpec = field(default_factory=lambda: PotSensorSpec(rate_hz=20.0))
    readback: PressureReadbackSpec = field(default_factory=PressureReadbackSpec)
    estimate_latency_s: float = 0.0
    length_filter_s: float = 0.1
    residual_filter_s: float = 0.5
    correction_tolerance_pa: float = 100.0
    feedback: str = "estimate"  # or "truth": the plant's tip every controller period
    # A transport between the gateway and the valve terminal (the CAN path: link thread,
    # bus, terminal): each command reaches the valves `command_latency_s` plus up to
    # `command_jitter_s` (uniform) after the gateway sent it, each read-back reaches the
    # estimator that much later (`readback_*`), in the order sent. Zero: the sim backend.
    command_latency_s: float = 0.0
    command_jitter_s: float = 0.0
    readback_latency_s: float = 0.0
    readback_jitter_s: float = 0.0


# The virtual arm's CAN path (`bha demo --backend can`) against the sim backend, measured on
# the two demos' bags (docs/validation.md, "The CAN path"): commands reach the valves 0.01 s
# later (fit residual 123 against 68 Pa rms: a jitter of about one gateway period), and the
# read-back reaches the estimator 0.04 s old against 0.02 s, at irregular instants (the
# gateway's 20 Hz poll on the wall clock, not in step with the simulator's read-back).
CAN_PATH = {"command_latency_s": 0.005, "command_jitter_s": 0.01, "readback_latency_s": 0.0,
            "readback_jitter_s": 0.04}


@dataclass
class LoopTrace:
    """Per controller period: time (s), true tip, estimated tip (as the controller sees
    it), reference (m), the commanded pressures (Pa) and the controller's computing time
    for the period (s: CPU time of this thread, which the machine's load does not inflate)."""

    time_s: list[float] = field(default_factory=list)
    true_tip_m: list[np.ndarray] = field(default_factory=list)
    estimated_tip_m: list[np.ndarray] = field(default_factory=list)
    command_pa: list[np.ndarray] = field(default_factory=list)
    update_cpu_s: list[float] = field(default_factory=list)

    def since(self, time_s: float) -> dict[str, np.ndarray]:
        """Arrays of the samples at or after `time_s`."""
        keep = np.asarray(self.time_s) >= time_s - 1e-9
        return {"time_s": np.asarray(self.time_s)[keep], "true_tip_m": np.asarray(self.true_tip_m)[keep],
                "estimated_tip_m": np.asarray(self.estimated_tip_m)[keep],
                "command_pa": np.asarray(self.command_pa)[keep]}


class SampledLoop:
    """Plant, sensors, estimator and controller stepped together on the plant's time step.

    Args:
        plant: the arm (full model, gravity as configured); reset to rest here.
        estimator_model: the estimator's full model (its correction; may be the plant's config).
        controller_model: the controller's model (may be wrong on purpose).
        calibration: the pots' calibration (the simulator's and the estimator's).
        timing: rates and delays.
        gains: controller gains (default: the controller node's for its feedback).
        seed: of the sensor noise.
    """

    def __init__(self, plant: FullArmModel, estimator_model: FullArmModel, controller_model: ArmModel,
                 calibration: PotCalibration, timing: LoopTiming | None = None,
                 gains: ControllerGains | None = None, seed: int = 0) -> None:
        self.timing = t = timing or LoopTiming()
        self.plant = plant
        self.dt_s = float(plant.dt_s)
        self.snap = plant.reset()
        channels = len(plant.bellows_names)
        self.valves = ValveModel(channels, t.valve_time_constant_s, t.valve_rate_limit_pa_per_s)
        self.slew = SlewLimiter(t.slew_rate_pa_per_s, channels=channels)
        self.pots = StringPots(calibration, t.pots, seed=seed + 1)
        self.readback = PressureReadback(t.readback, seed=seed)
        self.calibration = calibration
        offsets = (float(estimator_model.params.bellows_offset_m[0]), float(estimator_model.params.bellows_offset_m[1]))
        self.correction_model = ModelCorrection(estimator_model, offsets)
        self.correction: PlateCorrection | None = None
        self.max_pressure_pa = float(estimator_model.params.max_pressure_pa)
        self.filter = PressureAidedFilter(t.length_filter_s, t.residual_filter_s)
        self.estimator_config = EstimatorConfig(offsets, np.zeros(channels), 0.0, 0.0)
        if gains is None:
            gains = ControllerGains(filter_s=ESTIMATE_FILTER_S) if t.feedback == "estimate" else ControllerGains()
        self.controller = TipController(ArmTipModel(controller_model), channels, gains)
        self.setpoint_pa = np.zeros(channels)
        self.gateway_command_pa = np.zeros(channels)
        self._estimates: deque[tuple[float, np.ndarray]] = deque()  # (time it is seen, tip)
        self.seen_tip_m: np.ndarray | None = None
        self.trace = LoopTrace()
        self._step = 0
        self._controller_every = self._steps_per(t.controller_rate_hz)
        self._gateway_every = self._steps_per(t.gateway_rate_hz)
        self.slew.update(self.setpoint_pa, 0.0)
        self.valve_command_pa = np.zeros(channels)
        self._transport_rng = np.random.default_rng(seed + 2)
        self._commands = _Transport(t.command_latency_s, t.command_jitter_s, self._transport_rng)
        self._readbacks = _Transport(t.readback_latency_s, t.readback_jitter_s, self._transport_rng)

    def _steps_per(self, rate_hz: float) -> int:
        """Plant steps per period of `rate_hz` (must be a whole number)."""
        steps = int(round(1.0 / (rate_hz * self.dt_s)))
        if steps < 1 or abs(steps * rate_hz * self.dt_s - 1.0) > 1e-6:
            raise ValueError(f"rate {rate_hz} Hz is not a whole number of {self.dt_s} s plant steps")
        return steps

    @property
    def time_s(self) -> float:
        return self._step * self.dt_s

    def true_tip_m(self) -> np.ndarray:
        return self.snap.tip_position_m.copy()

    def set_target(self, target_m: np.ndarray):
        """New tip target (m, base frame); returns the controller's feedforward."""
        return self.controller.set_target(np.asarray(target_m, float))

    def run(self, seconds: float) -> None:
        """Advance the whole loop by `seconds` of simulated time."""
        for _ in range(int(round(seconds / self.dt_s))):
            self._tick()

    # --- one plant step and whatever is due at its end ------------------------------------
    def _tick(self) -> None:
        if self.timing.feedback == "truth" and self._step % self._controller_every == 0:
            self._estimates.append((self.time_s + self.timing.estimate_latency_s, self.true_tip_m()))
            while self._estimates and self._estimates[0][0] <= self.time_s + 1e-9:
                self.seen_tip_m = self._estimates.popleft()[1]
        if self._step % self._controller_every == 0 and self.seen_tip_m is not None and self.controller.ff is not None:
            cpu_s = time.thread_time()
            self.setpoint_pa = self.controller.update(self.seen_tip_m, self._controller_every * self.dt_s)
            self.trace.update_cpu_s.append(time.thread_time() - cpu_s)
            self.trace.time_s.append(self.time_s)
            self.trace.true_tip_m.append(self.true_tip_m())
            self.trace.estimated_tip_m.append(self.seen_tip_m.copy())
            self.trace.command_pa.append(self.setpoint_pa.copy())
        if self._step % self._gateway_every == 0:
            self.gateway_command_pa = self.slew.update(self.setpoint_pa, self.time_s)
            self._commands.send(self.time_s, self.gateway_command_pa)
        for command in self._commands.arrived(self.time_s):
            self.valve_command_pa = command
        pressures = self.valves.step(self.valve_command_pa, self.dt_s)
        self.snap = self.plant.advance(pressures[None, :])
        self._step += 1
        now = self.time_s
        reading = self.readback.offer(now, pressures)
        if reading is not None:
            self._readbacks.send(now, reading)
        for reading in self._readbacks.arrived(now):
            self._correct(np.clip(reading, 0.0, self.max_pressure_pa))
        counts = self.pots.offer(now, self.snap.bellows_lengths_m)
        if counts is not None and self.timing.feedback == "estimate":
            self._estimate(now, self.calibration.lengths_m(counts))
        while self._estimates and self._estimates[0][0] <= now + 1e-9:
            self.seen_tip_m = self._estimates.popleft()[1]

    def _correct(self, pressures_pa: np.ndarray) -> None:
        last = self.correction
        if last is None or np.max(np.abs(pressures_pa - last.pressures_pa)) > self.timing.correction_tolerance_pa:
            self.correction = self.correction_model.at(pressures_pa)

    def _estimate(self, now_s: float, lengths_m: np.ndarray) -> None:
        c = self.correction
        filtered = self.filter.update(now_s, lengths_m, None if c is None else c.lengths_m)
        tip = estimate(filtered, self.estimator_config, c).plate_poses[-1, :3]
        self._estimates.append((now_s + self.timing.estimate_latency_s, tip))


class _Transport:
    """Values that arrive `latency_s` plus up to `jitter_s` after they are sent, in order."""

    def __init__(self, latency_s: float, jitter_s: float, rng: np.random.Generator) -> None:
        self.latency_s, self.jitter_s, self.rng = latency_s, jitter_s, rng
        self._queue: deque[tuple[float, np.ndarray]] = deque()
        self._last_arrival_s = -np.inf

    def send(self, now_s: float, value: np.ndarray) -> None:
        extra = self.rng.uniform(0.0, self.jitter_s) if self.jitter_s > 0 else 0.0
        # In order: a frame never overtakes the one before it.
        self._last_arrival_s = max(self._last_arrival_s, now_s + self.latency_s + extra)
        self._queue.append((self._last_arrival_s, np.array(value, float)))

    def arrived(self, now_s: float) -> list[np.ndarray]:
        """The values that have arrived by `now_s`, oldest first (removed from the queue)."""
        out = []
        while self._queue and self._queue[0][0] <= now_s + 1e-9:
            out.append(self._queue.popleft()[1])
        return out
