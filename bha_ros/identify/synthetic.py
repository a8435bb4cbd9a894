"""Bags of a simulated identification run, made offline (no ROS): what `bha excite` records
from the simulator suite, for tests and for trying `bha identify` without an arm.

The chain per simulator step dt (the model's): the excitation's set-point in force ->
the gateway's slew limiter -> the valve model -> one model step (the whole run in one
compiled `run` call unless arm_state is recorded); recorded like the suite
records it: pressure_setpoint (each excitation sample), sim/pressure_command (when it
changes, as the gateway sends it), pressure and tip_pose (every step), arm_state optionally
(for bellows lengths). Optional Gaussian noise on the measured pressures and tip positions (the commands stay exact).
"""
from __future__ import annotations

from collections.abc import Mapping
from contextlib import ExitStack
from dataclasses import replace
from pathlib import Path

import numpy as np

from bha_ros.bag import BagWriter
from bha_ros.bag import messages as m
from bha_ros.command.slew import SlewLimiter
from bha_ros.identify.excitation import Excitation
from bha_ros.model.full.model import FullArmModel
from bha_ros.model.full.params import FullParams
from bha_ros.model.full.rotations import matrix_to_quaternion
from bha_ros.model.valves import ValveModel
from bha_ros.names import BELLOWS_NAMES

# Stamps start here (ns since the epoch): a zero stamp would mean "no stamp".
_T0_NS = 1_700_000_000 * 1_000_000_000


def simulate_to_bags(bags: Mapping[str | Path, tuple[float, float]], params: FullParams, excitation: Excitation, *,
                     valve: tuple[float, float] = (0.05, 1.5e6), slew_rate_pa_s: float = 1e6, seed: int = 0,
                     namespace: str = "bha", arm_state: bool = False) -> list[Path]:
    """Simulate `excitation` once on the model of `params` and write one bag per entry of
    `bags`: {path: (tip/length noise, m; pressure noise, Pa)}, each with its own noise draw."""
    ns = "/" + namespace.strip("/")
    model = FullArmModel(params)
    model.reset()
    valves = ValveModel(6, *valve)
    slew = SlewLimiter(slew_rate_pa_s, channels=6)
    dt = model.dt_s
    steps = int(round(excitation.duration_s / dt))
    # the inputs first (they do not depend on the arm): set-point sample, gateway command,
    # valve output per step
    samples = np.empty(steps + 1, dtype=int)
    commands, pressures = np.empty((steps + 1, 6)), np.empty((steps + 1, 6))
    for k in range(steps + 1):
        t = k * dt
        samples[k] = min(int(np.floor(t * excitation.rate_hz + 1e-9)), len(excitation.times_s) - 1)
        commands[k] = slew.update(excitation.setpoints_pa[samples[k]], t)
        pressures[k] = valves.step(commands[k], dt) if k else valves.pressure_pa
    # then the arm: one compiled run, or step by step where whole snapshots are recorded
    snaps = [model.snapshot()]
    if arm_state:
        snaps += [model.step(p) for p in pressures[1:]]
        poses = np.array([snap.plate_poses[-1] for snap in snaps])
    else:
        run = model.run(pressures[1:])
        poses = np.vstack([snaps[0].plate_poses[-1],
                           np.hstack([run.tip_position_m, matrix_to_quaternion(run.tip_rotation)])])
    last_sample = -1
    noise = list(bags.values())
    rngs = [np.random.default_rng([seed, i]) for i in range(len(noise))]
    with ExitStack() as stack:
        writers = [stack.enter_context(BagWriter(path, chunk_duration_s=5.0)) for path in bags]

        def write(topic: str, message, stamp_ns: int, bag: BagWriter, data: bytes | None = None) -> None:
            bag.write(topic, message.__msgtype__, data or m.serialize(message), stamp_ns)

        last_command = None
        for k in range(steps + 1):
            stamp = _T0_NS + int(round(k * dt * 1e9))
            sample, command = samples[k], commands[k]
            # the gateway sends a command when it changes (the exact messages are shared by all bags)
            exact = []
            if sample != last_sample:
                exact.append((f"{ns}/pressure_setpoint",
                              m.bellows_pressures(BELLOWS_NAMES, excitation.setpoints_pa[sample], stamp)))
            if last_command is None or not np.array_equal(command, last_command):
                exact.append((f"{ns}/sim/pressure_command", m.bellows_pressures(BELLOWS_NAMES, command, stamp)))
                last_command = command
            serialized = [(topic, msg, m.serialize(msg)) for topic, msg in exact]
            for bag, (pose_noise, pressure_noise), rng in zip(writers, noise, rngs):
                for topic, msg, data in serialized:
                    write(topic, msg, stamp, bag, data)
                pressure = pressures[k]
                if pressure_noise:
                    pressure = pressure + rng.normal(0.0, pressure_noise, 6)
                write(f"{ns}/pressure", m.bellows_pressures(BELLOWS_NAMES, pressure, stamp), stamp, bag)
                pose = poses[k].copy()
                if pose_noise:
                    pose[:3] += rng.normal(0.0, pose_noise, 3)
                write(f"{ns}/tip_pose", m.pose_stamped(pose, stamp, "bha_base"), stamp, bag)
                if arm_state:
                    snap = snaps[k]
                    noisy = replace(snap, bellows_lengths_m=snap.bellows_lengths_m
                                    + (rng.normal(0.0, pose_noise, 6) if pose_noise else 0.0))
                    write(f"{ns}/arm_state", m.arm_state(noisy, BELLOWS_NAMES, stamp, "bha_base"), stamp, bag)
            last_sample = sample
    return [Path(p) for p in bags]


