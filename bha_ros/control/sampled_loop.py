"""The tip loop in one process, with the hardware's sample rates and delays, on simulated time.

What runs over DDS (simulator, pressure_command, estimator, controller), as plain calls on
one clock, so the control law can be tested deterministically with every delay the real arm
has and none that only this machine's load adds:

    controller (rate_hz, on the latest estimate, seen `estimate_latency_s` late)
      -> the arm of bha_ros.sensed_arm: the gateway's check and slew limiter, valves, plant,
         pots and pressure read-back, estimator (pressure-aided length filter, model
         correction at the read-back, constant curvature) -> controller.

The estimator's correction is solved at once when a read-back arrives (the node solves it
in a worker thread, normally within one pot period); `estimate_latency_s` adds the computing
time of a loaded machine where it matters: between the pot reading and the controller.
"""
from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from bha_ros.control.model_adapter import ArmTipModel
from bha_ros.control.tip_controller import ESTIMATE_FILTER_S, ControllerGains, TipController
from bha_ros.model.full.model import FullArmModel
from bha_ros.model.interface import ArmModel
from bha_ros.sensed_arm import ArmChain, SensedArm, steps_per_period
from bha_ros.sensors.string_pots import PotCalibration


@dataclass(frozen=True)
class LoopTiming:
    """The controller's rate (Hz), the estimate's extra latency (s), the feedback ("estimate",
    or "truth": the plant's tip every controller period) and the arm's chain (gateway,
    valves, sensors, estimator: rates and delays); defaults are the nodes' and the sensors'."""

    controller_rate_hz: float = 50.0
    estimate_latency_s: float = 0.0
    feedback: str = "estimate"
    chain: ArmChain = field(default_factory=ArmChain)


# The virtual arm's CAN path (`bha demo --backend can`) against the sim backend, measured on
# the two demos' bags (docs/validation.md, "Tip control on both backends"): commands reach the
# valves 0.01 s later (fit residual 123 against 68 Pa rms: a jitter of about one gateway
# period), and the read-back reaches the estimator 0.04 s old against 0.02 s, at irregular
# instants (the gateway's 20 Hz poll on the wall clock, not in step with the simulator's).
# ArmChain's transport fields: `LoopTiming(chain=ArmChain(**CAN_PATH))`.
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
    """The arm (bha_ros.sensed_arm.SensedArm) and the controller stepped together on the
    plant's time step.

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
        self.arm = SensedArm(plant, estimator_model, calibration, t.chain)
        self.dt_s = self.arm.dt_s
        self.arm.reset(np.random.default_rng(seed))
        channels = len(plant.bellows_names)
        if gains is None:
            gains = ControllerGains(filter_s=ESTIMATE_FILTER_S) if t.feedback == "estimate" else ControllerGains()
        self.controller = TipController(ArmTipModel(controller_model), channels, gains)
        self.setpoint_pa = np.zeros(channels)
        self._estimates: deque[tuple[float, np.ndarray]] = deque()  # (time it is seen, tip)
        self._estimate_time_s: float | None = None  # of the newest estimate queued
        self.seen_tip_m: np.ndarray | None = None
        self.trace = LoopTrace()
        self._step = 0
        self._controller_every = steps_per_period(t.controller_rate_hz, self.dt_s)

    @property
    def time_s(self) -> float:
        return self._step * self.dt_s

    def true_tip_m(self) -> np.ndarray:
        return self.arm.snap.tip_position_m.copy()

    def set_target(self, target_m: np.ndarray):
        """New tip target (m, base frame); returns the controller's feedforward."""
        return self.controller.set_target(np.asarray(target_m, float))

    def run(self, seconds: float) -> None:
        """Advance the whole loop by `seconds` of simulated time."""
        for _ in range(int(round(seconds / self.dt_s))):
            self._tick()

    # --- one plant step and whatever is due at its end ------------------------------------
    def _tick(self) -> None:
        latency = self.timing.estimate_latency_s
        due = self._step % self._controller_every == 0
        if self.timing.feedback == "truth" and due:
            self._estimates.append((self.time_s + latency, self.true_tip_m()))
            self._see(self.time_s)
        if due and self.seen_tip_m is not None and self.controller.ff is not None:
            cpu_s = time.thread_time()
            self.setpoint_pa = self.controller.update(self.seen_tip_m, self._controller_every * self.dt_s)
            self.trace.update_cpu_s.append(time.thread_time() - cpu_s)
            self.arm.command(self.setpoint_pa)
            self.trace.time_s.append(self.time_s)
            self.trace.true_tip_m.append(self.true_tip_m())
            self.trace.estimated_tip_m.append(self.seen_tip_m.copy())
            self.trace.command_pa.append(self.setpoint_pa.copy())
        self.arm.step()
        self._step += 1
        if self.timing.feedback == "estimate" and self.arm.estimate_time_s != self._estimate_time_s:
            self._estimate_time_s = self.arm.estimate_time_s
            self._estimates.append((self.arm.estimate_time_s + latency, self.arm.estimated_tip_m.copy()))
        self._see(self.time_s)

    def _see(self, now_s: float) -> None:
        """The controller sees the estimates due by now."""
        while self._estimates and self._estimates[0][0] <= now_s + 1e-9:
            self.seen_tip_m = self._estimates.popleft()[1]
