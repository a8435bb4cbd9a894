"""One simulated arm in one process: gateway, valves, plant, sensors, estimator, on simulated time.

What runs over DDS as the simulator, the pressure_command gateway and the estimator, as
plain calls on one clock, from the same modules; the one chain under the in-process tip loop
(bha_ros.control.sampled_loop, which adds the controller) and the learning environments
(bha_ros.learn, which add the task):

    set-point (Pa) -> the gateway's check (command/validate.py: a refused set-point leaves
    the last valid one in force, as the gateway does) -> slew limiter (command/slew.py, one
    update at the start of every gateway period, `gateway_rate_hz`: at the gateway's 100 Hz
    and the model's 10 ms every step, so a new set-point starts to move the command one
    step later)
    -> valves (model/valves.py) -> plant (the full model, one step per dt_s)
    -> pots (sensors/string_pots.py) and pressure read-back (sensors/pressure_readback.py)
    -> estimator (estimation/: pressure-aided length filter, optionally the model correction
    at the read-back, constant curvature).

Every sensor reports once at reset (time 0), so an observation exists from the first step.
"""
from __future__ import annotations

import copy
from collections import deque
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from bha_ros.command.slew import DEFAULT_SLEW_RATE_PA_PER_S, SlewLimiter
from bha_ros.command.validate import Rejection, check_max_pressure, validate_setpoint
from bha_ros.estimation.constant_curvature import plate_frames, section_arcs
from bha_ros.estimation.estimator import PressureAidedFilter
from bha_ros.estimation.model_correction import ModelCorrection, PlateCorrection
from bha_ros.model.full.model import FullArmModel
from bha_ros.model.valves import ValveModel
from bha_ros.names import BELLOWS_NAMES
from bha_ros.sensors.pressure_readback import PressureReadback, PressureReadbackSpec
from bha_ros.sensors.string_pots import PotCalibration, PotSensorSpec, StringPots
from bha_ros.snapshot import ArmSnapshot


@dataclass(frozen=True)
class ArmChain:
    """Figures of the chain; defaults are the nodes' (config/pressure_command.yaml,
    config/estimator.yaml) and the sensors'. gateway_rate_hz: the gateway's output rate (a
    whole number of model steps per period).

    estimator_correction: the estimator node's model correction at each read-back (a static
    solve of the full model whenever the read-back moved by more than
    `correction_tolerance_pa`; the node's default, and by far the dearest part of a step);
    False estimates by constant curvature from the filtered pot lengths alone.
    """

    max_pressure_pa: float = 150_000.0
    gateway_rate_hz: float = 100.0
    slew_rate_pa_per_s: float = DEFAULT_SLEW_RATE_PA_PER_S
    valve_time_constant_s: float = 0.05
    valve_rate_limit_pa_per_s: float = 1.5e6
    pots: PotSensorSpec = field(default_factory=lambda: PotSensorSpec(rate_hz=20.0))
    readback: PressureReadbackSpec = field(default_factory=PressureReadbackSpec)
    length_filter_s: float = 0.1
    residual_filter_s: float = 0.5
    correction_tolerance_pa: float = 100.0
    estimator_correction: bool = True
    # A transport between the gateway and the valve terminal (the CAN path: link thread, bus,
    # terminal): each command reaches the valves `command_latency_s` plus up to
    # `command_jitter_s` (uniform) after the gateway sent it, each read-back reaches the
    # estimator that much later (`readback_*`), in the order sent. Zero: the sim backend.
    command_latency_s: float = 0.0
    command_jitter_s: float = 0.0
    readback_latency_s: float = 0.0
    readback_jitter_s: float = 0.0


class PlantOutput(NamedTuple):
    """What the chain takes of a plant step when the plant is stepped elsewhere (a batch of
    arms, bha_ros.model.full.arms): bellows lengths (6,) and tip position (3,), m."""

    bellows_lengths_m: np.ndarray
    tip_position_m: np.ndarray


@dataclass(frozen=True)
class ArmReading:
    """What one arm shows after a step, sensed and true.

    Sensed (what the hardware and the estimator give): pot_lengths_m (6,) calibrated lengths
    of the latest pot reading; readback_pa (6,) the latest pressure read-back; estimated_tip_m
    (3,) the estimator's latest tip. True (the simulator's): lengths_m, pressures_pa (the
    valves' output), tip_m. command_pa (6,): the slew-limited command the gateway forwards;
    setpoint_pa (6,): the set-point in force (the last one the check accepted).
    """

    pot_lengths_m: np.ndarray
    readback_pa: np.ndarray
    estimated_tip_m: np.ndarray
    lengths_m: np.ndarray
    pressures_pa: np.ndarray
    tip_m: np.ndarray
    command_pa: np.ndarray
    setpoint_pa: np.ndarray


class SensedArm:
    """The chain of the module docstring for one arm.

    Args:
        plant: the arm (full model; gravity as built). Replace it between episodes with
            `reset(plant=...)` (domain randomisation).
        estimator_model: the estimator's own full model (the nominal config: the estimator
            does not know a randomised plant); used only with `chain.estimator_correction`.
        calibration: the pots' calibration (the simulator's and the estimator's).
        chain: rates, limits and delays.
    """

    def __init__(self, plant: FullArmModel, estimator_model: FullArmModel, calibration: PotCalibration,
                 chain: ArmChain | None = None) -> None:
        self.chain = c = chain or ArmChain()
        self.max_pressure_pa = check_max_pressure(c.max_pressure_pa)
        self.plant = plant
        self.dt_s = float(plant.dt_s)
        self.channels = BELLOWS_NAMES
        self.calibration = calibration
        offsets = (float(estimator_model.params.bellows_offset_m[0]), float(estimator_model.params.bellows_offset_m[1]))
        self.correction_model = ModelCorrection(estimator_model, offsets) if c.estimator_correction else None
        self._pristine_estimator = copy.deepcopy(estimator_model)  # each episode's, see reset
        self.offsets_m = offsets
        self.estimator_max_pa = float(estimator_model.params.max_pressure_pa)
        self.valves = ValveModel(6, c.valve_time_constant_s, c.valve_rate_limit_pa_per_s)
        self.slew = SlewLimiter(c.slew_rate_pa_per_s, channels=6)
        self.filter = PressureAidedFilter(c.length_filter_s, c.residual_filter_s)
        self.pots = StringPots(calibration, c.pots, seed=0)
        self.readback = PressureReadback(c.readback, seed=0)
        self.time_s = 0.0
        self.last_rejection: Rejection | None = None
        self._setpoint = np.zeros(6)
        self._gateway_every = steps_per_period(c.gateway_rate_hz, self.dt_s)
        self._steps = 0
        self._command = np.zeros(6)
        self._valve_command = np.zeros(6)
        self._commands = DelayLine(c.command_latency_s, c.command_jitter_s)
        self._readbacks = DelayLine(c.readback_latency_s, c.readback_jitter_s)

    def reset(self, rng: np.random.Generator, plant: FullArmModel | None = None) -> ArmReading:
        """Vented and at rest at t = 0, sensor noise drawn from `rng`; `plant` replaces the
        plant (same time step)."""
        if plant is not None:
            if plant.dt_s != self.dt_s:
                raise ValueError(f"plant time step {plant.dt_s} s: this arm steps {self.dt_s} s")
            self.plant = plant
        self.snap: ArmSnapshot | PlantOutput = self.plant.reset()
        self.time_s = 0.0
        self._steps = 0
        self._command = np.zeros(6)
        self._valve_command = np.zeros(6)
        self._setpoint = np.zeros(6)
        self.last_rejection = None
        self.valves.reset()
        self.slew.reset(np.zeros(6), 0.0)
        self.filter.reset()
        self.correction: PlateCorrection | None = None
        if self.correction_model is not None:
            # its static solves start from its last solution: a fresh copy makes the episode
            # independent of the ones before it (the same seed repeats it exactly)
            self.correction_model.model = copy.deepcopy(self._pristine_estimator)
        self.pots.rng, self.readback.rng = (np.random.default_rng(s) for s in rng.integers(0, 2**63, 2))
        # drawn only with a jitter: the sim backend's episodes stay those of a chain without one
        jitter = np.random.default_rng(rng.integers(0, 2**63)) if self._commands.jitter_s or self._readbacks.jitter_s \
            else None
        self._commands.reset(jitter)
        self._readbacks.reset(jitter)
        self.pots.reset()
        self.readback.reset()
        self.estimate_time_s = -1.0  # none yet: every sensor reports at reset, in _sense
        self._sense(np.zeros(6), at_reset=True)
        return self.reading()

    def command(self, setpoint_pa: np.ndarray) -> Rejection | None:
        """Offer a set-point (Pa, channel order) to the gateway's check; None if accepted,
        else why not (the previous set-point stays in force, as on the gateway)."""
        values = np.asarray(setpoint_pa, dtype=float).tolist()
        result = validate_setpoint((), values, self.channels, self.max_pressure_pa)
        if isinstance(result, Rejection):
            self.last_rejection = result
            return result
        self._setpoint = result
        return None

    def step(self) -> None:
        """One model step (dt_s) of the chain.

        Raises:
            ConvergenceError, NumericalFault: the plant failed (it keeps its previous state).
        """
        pressures = self.begin_step()
        self.end_step(pressures, self.plant.step(pressures))

    def begin_step(self) -> np.ndarray:
        """The first half of `step`: the gateway (when due) and the valves; the pressures
        (Pa, (6,)) the plant is to step at."""
        if self._steps % self._gateway_every == 0:
            self._command = self.slew.update(self._setpoint, self.time_s)
            self._commands.send(self.time_s, self._command)
        for command in self._commands.arrived(self.time_s):
            self._valve_command = command
        return self.valves.step(self._valve_command, self.dt_s)

    def end_step(self, pressures_pa: np.ndarray, plant: ArmSnapshot | PlantOutput) -> None:
        """The second half: the plant stepped at `pressures_pa` (its snapshot, or what a batch
        gives of it), then the sensors and the estimator."""
        self.snap = plant
        self._steps += 1
        self.time_s = self._steps * self.dt_s
        self._sense(pressures_pa)

    def _sense(self, pressures_pa: np.ndarray, at_reset: bool = False) -> None:
        reading = self.readback.offer(self.time_s, pressures_pa)
        if at_reset:  # every sensor reports at once, nothing in transit yet
            arrived = [] if reading is None else [reading]
        else:
            if reading is not None:
                self._readbacks.send(self.time_s, reading)
            arrived = self._readbacks.arrived(self.time_s)
        for reading in arrived:
            self.readback_pa = reading
            if self.correction_model is not None:
                p = np.clip(reading, 0.0, self.estimator_max_pa)  # the estimator node's clip
                last = self.correction
                if last is None or np.max(np.abs(p - last.pressures_pa)) > self.chain.correction_tolerance_pa:
                    self.correction = self.correction_model.at(p)
        counts = self.pots.offer(self.time_s, self.snap.bellows_lengths_m)
        if counts is not None:
            self.pot_lengths_m = self.calibration.lengths_m(counts)
            c = self.correction
            filtered = self.filter.update(self.time_s, self.pot_lengths_m, None if c is None else c.lengths_m)
            self.estimated_tip_m = self.tip_from_lengths(filtered, c)
            self.estimate_time_s = self.time_s  # the newest estimate's (its pot reading's) time

    def tip_from_lengths(self, lengths_m: np.ndarray, correction: PlateCorrection | None) -> np.ndarray:
        """The tip (m) of bha_ros.estimation.estimator.estimate for these filtered lengths,
        without its covariance (twelve more evaluations of the kinematics: most of a step's
        cost, and an observation has no use for it)."""
        tip = plate_frames(section_arcs(lengths_m, self.offsets_m))[-1][0]
        return tip if correction is None else tip + correction.offsets_m[-1]

    def reading(self) -> ArmReading:
        """The arm now (copies)."""
        return ArmReading(self.pot_lengths_m.copy(), self.readback_pa.copy(), self.estimated_tip_m.copy(),
                          self.snap.bellows_lengths_m.copy(), self.valves.pressure_pa.copy(),
                          self.snap.tip_position_m.copy(), self._command.copy(), self._setpoint.copy())


def steps_per_period(rate_hz: float, dt_s: float) -> int:
    """Model steps (dt_s each) per period of `rate_hz`.

    Raises:
        ValueError: the period is not a whole number of steps.
    """
    steps = int(round(1.0 / (rate_hz * dt_s)))
    if steps < 1 or abs(steps * rate_hz * dt_s - 1.0) > 1e-6:
        raise ValueError(f"rate {rate_hz} Hz is not a whole number of {dt_s} s plant steps")
    return steps


class DelayLine:
    """Values that arrive `latency_s` plus up to `jitter_s` (uniform) after they are sent, in
    the order sent (a CAN frame never overtakes the one before it)."""

    def __init__(self, latency_s: float, jitter_s: float) -> None:
        if latency_s < 0 or jitter_s < 0:
            raise ValueError(f"latency {latency_s} s, jitter {jitter_s} s: both must be >= 0")
        self.latency_s, self.jitter_s = float(latency_s), float(jitter_s)
        self.rng: np.random.Generator | None = None
        self._queue: deque[tuple[float, np.ndarray]] = deque()
        self._last_arrival_s = -np.inf

    def reset(self, rng: np.random.Generator | None) -> None:
        """Empty; `rng` draws the jitter (needed when jitter_s > 0)."""
        if self.jitter_s > 0 and rng is None:
            raise ValueError("a delay line with jitter needs a random generator")
        self.rng = rng
        self._queue = deque()
        self._last_arrival_s = -np.inf

    def send(self, now_s: float, value: np.ndarray) -> None:
        if self.jitter_s > 0 and self.rng is None:
            raise ValueError("a delay line with jitter needs a random generator: reset it with one first")
        extra = float(self.rng.uniform(0.0, self.jitter_s)) if self.rng is not None and self.jitter_s > 0 else 0.0
        self._last_arrival_s = max(self._last_arrival_s, now_s + self.latency_s + extra)
        self._queue.append((self._last_arrival_s, np.array(value, float)))

    def arrived(self, now_s: float) -> list[np.ndarray]:
        """The values that have arrived by `now_s`, oldest first (taken off the line)."""
        out = []
        while self._queue and self._queue[0][0] <= now_s + 1e-9:
            out.append(self._queue.popleft()[1])
        return out
