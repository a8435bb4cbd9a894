"""`bha modes`, `bha static`, `bha simulate`: the arm models from the command line.

These work with any `ArmModel` (bha_ros.model.interface): they use only the protocol and merge
`ArmSnapshot.extra` into their JSON. Options a model cannot take (e.g. `--flow-velocity`
for a model without flow, `--rotation-bar` for the paper model) are an error naming the option.
"""
from __future__ import annotations

import argparse
import csv
import importlib
import inspect
import json
import math
import sys
from pathlib import Path

import numpy as np

from bha_ros.cli_args import add_config, add_json
from bha_ros.config_file import Section
from bha_ros.errors import BhaError
from bha_ros.model.build import MODEL_KINDS, build_model
from bha_ros.model.interface import ArmModel
from bha_ros.names import CHANNEL_NAMES
from bha_ros.paths import make_output_dir
from bha_ros.snapshot import ArmSnapshot

PA_PER_BAR = 1e5
_MAX_STEPS = 5_000_000
# At most this many node-position frames are kept during `simulate` (for backbone.png).
_MAX_FRAMES = 5000
_BACKBONE_INSTANTS = 6
# Runs of at least this many steps report progress on stderr every 10 %.
_PROGRESS_MIN_STEPS = 20_000
_END_EFFECTOR_NOTE = (
    "The full model (config/arm.yaml) has the rotation section and the gripper after the bellows\n"
    "(--rotation-bar, --gripper-bar: their channels' pressures, default 0; pressure closes the\n"
    "gripper) and reports the joint angle and the gripper opening. The paper model keeps the seed's\n"
    "two bending sections only: it refuses --rotation-bar and --gripper-bar.")

def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the modes, static and simulate subcommands."""
    fmt = argparse.RawDescriptionHelpFormatter

    modes = subparsers.add_parser(
        "modes", formatter_class=fmt, help="natural frequencies of the arm (Hz)",
        description="Natural frequencies (Hz, lowest first) of the arm model about its equilibrium,\n"
                    "at the configured bellows pressures and flow velocities (or the overrides).",
        epilog="examples:\n"
               "  bha modes --config config/paper.yaml\n"
               "  bha modes --config config/paper.yaml --count 3 --pressure-pa 0 --flow-velocity 0\n"
               "  bha modes --config config/paper.yaml --elements 16 --mass consistent --json\n"
               "  bha modes --config config/arm.yaml --count 3 --pressures-bar 1 0 0 0 0 0")
    add_config(modes)
    modes.add_argument("--count", type=int, default=6, metavar="N", help="how many frequencies (default 6)")
    modes.add_argument("--elements", type=int, metavar="N",
                       help="FE elements per bellows (default: the config's, 9 in the paper)")
    modes.add_argument("--mass", choices=("lumped", "consistent"),
                       help="mass matrix: lumped (the paper's) or consistent (default: the config's)")
    modes.add_argument("--pressure-pa", type=float, metavar="P",
                       help="gauge pressure for every bellows, Pa (replaces the config's values)")
    modes.add_argument("--flow-velocity", type=float, metavar="V",
                       help="air flow velocity for every bellows, m/s (replaces the config's values)")
    _add_pressures_option(modes)
    add_json(modes)
    modes.set_defaults(handler=run_modes)

    static = subparsers.add_parser(
        "static", formatter_class=fmt, help="static deflection under the configured loads",
        description="Static equilibrium of the arm under the bellows pressures and the loads of the\n"
                    "config, plus an optional tip force. Positions in metres in the base frame:\n"
                    "z along the undeformed arm; the paper model moves in the x-z plane.",
        epilog="examples:\n"
               "  bha static --config config/paper.yaml\n"
               "  bha static --config config/paper.yaml --tip-force 0.5 0 0 --json\n"
               "  bha static --config config/arm.yaml --pressures-bar 1 0 0 0 0 0 --no-gravity\n"
               "  bha static --config config/arm.yaml --rotation-bar 0.75 --gripper-bar 1.5\n"
               "\n" + _END_EFFECTOR_NOTE)
    add_config(static)
    _add_load_options(static)
    add_json(static)
    static.set_defaults(handler=run_static)

    simulate = subparsers.add_parser(
        "simulate", formatter_class=fmt, help="time response; writes a CSV and two plots",
        description="Integrate the arm in time from rest (undeformed), the loads switched on at t = 0,\n"
                    "and write to DIR:\n"
                    "  tip_response.csv  time_s, tip_x_m, tip_y_m, tip_z_m at every step (the full model adds\n"
                    "                    rotation_angle_rad, gripper_position_m)\n"
                    "  tip_response.png  tip transverse displacement against time (the seed's Fig. 4)\n"
                    "  backbone.png      the bellows' nodes at several instants of one period (Fig. 5)\n"
                    "and report the dominant period of the tip motion.",
        epilog="examples:\n"
               "  bha simulate --config config/paper.yaml --duration 1\n"
               "  bha simulate --config config/paper.yaml --duration 3 --dt 0.0005 --out /tmp/run --json\n"
               "  bha simulate --config config/arm.yaml --duration 4 --rotation-bar 1.5 --gripper-bar 1.5\n"
               "\n" + _END_EFFECTOR_NOTE)
    add_config(simulate)
    simulate.add_argument("--duration", type=float, required=True, metavar="T", help="simulated time, s")
    simulate.add_argument("--dt", type=float, metavar="DT",
                          help="time step, s (default: the config's dt or time_step: 1 ms in config/paper.yaml, "
                               "10 ms in config/arm.yaml)")
    simulate.add_argument("--out", default="out/simulate", metavar="DIR",
                          help="folder for the CSV and plots (created; default out/simulate)")
    _add_load_options(simulate)
    add_json(simulate, help="print one JSON summary on stdout (progress, if any, goes to stderr)")
    simulate.set_defaults(handler=run_simulate)


def _add_pressures_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--pressures-bar", type=float, nargs=6, metavar=("P1", "P2", "P3", "P4", "P5", "P6"),
                        help="gauge pressure of each bellows, bar, order s1_b1 s1_b2 s1_b3 s2_b1 s2_b2 "
                             "s2_b3 (default: the model's configured pressures)")


def _add_load_options(parser: argparse.ArgumentParser) -> None:
    _add_pressures_option(parser)
    parser.add_argument("--rotation-bar", type=float, metavar="P",
                        help="gauge pressure of the rotation section's channel, bar (full model; default 0)")
    parser.add_argument("--gripper-bar", type=float, metavar="P",
                        help="gauge pressure of the gripper's channel, bar (full model; default 0: open)")
    parser.add_argument("--tip-force", type=float, nargs=3, metavar=("FX", "FY", "FZ"),
                        help="extra force on the tip plate, N, base frame (the paper model is planar: "
                             "FY and FZ must be 0)")
    parser.add_argument("--no-gravity", action="store_true",
                        help="switch gravity off (the paper model has no gravity: accepted, no effect)")


# ---- handlers ---------------------------------------------------------------------------
def run_modes(args: argparse.Namespace) -> int:
    if args.count < 1:
        raise BhaError(f"--count must be >= 1, got {args.count}")
    model, kind = _build(args.config, {"--elements": ("elements_per_bellows", args.elements),
                                       "--mass": ("mass", args.mass),
                                       "--pressure-pa": ("pressure_pa", args.pressure_pa),
                                       "--flow-velocity": ("flow_velocity_m_s", args.flow_velocity)})
    if args.pressures_bar is not None and args.pressure_pa is not None:
        raise BhaError("give either --pressure-pa (one pressure for every bellows) or --pressures-bar "
                       "(six), not both")
    rest = model.reset()
    pressures = _pressures_pa(args, rest)
    freqs = model.modes(args.count, pressures)
    if args.json:
        _print_json({"model": kind, "config": str(args.config), "frequencies_hz": freqs.tolist(),
                     "pressures_pa": pressures.tolist(), **rest.extra})
    else:
        print(f"{kind} model, {args.config}: pressures {_pressure_text(pressures)}")
        for i, f in enumerate(freqs, 1):
            print(f"  mode {i}: {f:10.4f} Hz   (period {1.0 / f:.4f} s)")
    return 0


def run_static(args: argparse.Namespace) -> int:
    model, kind = _build(args.config, _gravity_override(args))
    pressures = _with_end_effector(args, model, kind, _pressures_pa(args, model.reset()))
    snap = model.static(pressures, _tip_wrench(args))
    if args.json:
        _print_json({"model": kind, "config": str(args.config), **_snapshot_json(model, snap)})
    else:
        print(f"{kind} model, {args.config}: pressures {_pressure_text(pressures)}")
        print("  tip position (m): " + _vector_text(snap.tip_position_m))
        print("  tip quaternion (qx qy qz qw): " + _vector_text(snap.tip_quaternion))
        for i, pose in enumerate(snap.plate_poses, 1):
            print(f"  plate {i} position (m): " + _vector_text(pose[:3]))
        _print_end_effector(snap)
    return 0


def run_simulate(args: argparse.Namespace) -> int:
    # Imported here: matplotlib and scipy.optimize take about a second to import, and only
    # this command needs them (`bha --help` and the other commands stay quick).
    from bha_ros.analysis.plots import plot_backbones, plot_tip_response
    from bha_ros.analysis.signal import dominant_period_s

    if not (math.isfinite(args.duration) and args.duration > 0):
        raise BhaError(f"--duration must be a positive number of seconds, got {args.duration}")
    overrides = _gravity_override(args)
    if args.dt is not None:
        if not (math.isfinite(args.dt) and args.dt > 0):
            raise BhaError(f"--dt must be a positive number of seconds, got {args.dt}")
        overrides["--dt"] = ("dt_s", args.dt)
    model, kind = _build(args.config, overrides)
    dt = float(model.dt_s)
    steps = int(round(args.duration / dt))
    if not 1 <= steps <= _MAX_STEPS:
        raise BhaError(f"--duration {args.duration} s at a step of {dt} s gives {steps} steps; "
                       f"allowed 1 to {_MAX_STEPS}")
    out_dir = make_output_dir(args.out)

    rest = model.reset()
    pressures = _with_end_effector(args, model, kind, _pressures_pa(args, rest))
    wrench = _tip_wrench(args)
    history = _run(model, rest, pressures, wrench, steps)

    transverse = history.tip[:, int(np.argmax(np.ptp(history.tip[:, :2], axis=0)))]
    try:
        period: float | None = dominant_period_s(history.time, transverse)
        period_note = ""
    except BhaError as exc:
        period, period_note = None, str(exc)

    label = _pressure_text(pressures)
    csv_path = out_dir / "tip_response.csv"
    _write_csv(csv_path, history.time, history.tip, history.end_effector)
    tip_png = plot_tip_response(history.time, history.tip, out_dir / "tip_response.png",
                                f"Tip response, {kind} model", label, source=f"config {args.config}")
    span = period if period is not None else history.time[-1]
    frames = history.frames_over(span, _BACKBONE_INSTANTS)
    span_text = f"one period ({period:.3f} s)" if period is not None else "the run"
    backbone_png = plot_backbones(frames, out_dir / "backbone.png",
                                  f"Backbones over {span_text}, {kind} model\n{label}",
                                  source=f"config {args.config}")

    final = history.last
    summary = {"model": kind, "config": str(args.config), "duration_s": steps * dt, "dt_s": dt,
               "steps": steps, "pressures_pa": pressures.tolist(), "dominant_period_s": period,
               "tip_final": final.tip_position_m.tolist(),
               "tip_x_range_m": [float(history.tip[:, 0].min()), float(history.tip[:, 0].max())],
               "files": {"csv": str(csv_path), "tip_response": str(tip_png), "backbone": str(backbone_png)},
               **_end_effector_json(final), **final.extra}
    if period_note:
        summary["dominant_period_note"] = period_note
    if args.json:
        _print_json(summary)
    else:
        print(f"{kind} model, {args.config}: {steps} steps of {dt} s, pressures {label}")
        print("  dominant period of the tip: " + (f"{period:.4f} s" if period is not None else period_note))
        print("  final tip position (m): " + _vector_text(final.tip_position_m))
        _print_end_effector(final, "final ")
        print(f"  wrote {csv_path}, {tip_png}, {backbone_png}")
    return 0


# ---- helpers ----------------------------------------------------------------------------
class _History:
    """Tip at every step and node positions at (at most _MAX_FRAMES) evenly spaced steps."""

    def __init__(self, steps: int, first: ArmSnapshot) -> None:
        self.time = np.empty(steps + 1)
        self.tip = np.empty((steps + 1, 3))
        # joint angle (rad) and gripper opening (m) at every step; None without end effector
        self.end_effector = np.empty((steps + 1, 2)) if first.end_effector_state.size else None
        self.every = max(1, math.ceil((steps + 1) / _MAX_FRAMES))
        self.frames: list[tuple[float, list[np.ndarray]]] = []
        self.last = first
        self.record(0, first)

    def record(self, k: int, snap: ArmSnapshot) -> None:
        self.time[k] = snap.time_s
        self.tip[k] = snap.tip_position_m
        if self.end_effector is not None:
            self.end_effector[k] = snap.end_effector_state[[0, 2]]
        if k % self.every == 0:
            self.frames.append((snap.time_s, [n.copy() for n in snap.node_positions_m]))
        self.last = snap

    def frames_over(self, span_s: float, count: int) -> list[tuple[float, list[np.ndarray]]]:
        """`count` kept frames nearest to evenly spaced instants over [0, span_s)."""
        times = np.array([t for t, _ in self.frames])
        wanted = times[0] + span_s * np.arange(count) / count
        picks = sorted({int(np.argmin(np.abs(times - t))) for t in wanted})
        return [self.frames[i] for i in picks]


def _run(model: ArmModel, rest: ArmSnapshot, pressures: np.ndarray, wrench: np.ndarray | None,
         steps: int) -> _History:
    history = _History(steps, rest)
    report_every = steps // 10 if steps >= _PROGRESS_MIN_STEPS else 0
    for k in range(1, steps + 1):
        history.record(k, model.step(pressures, wrench))
        if report_every and k % report_every == 0:
            print(f"bha simulate: {100 * k // steps} % ({k * model.dt_s:.2f} s simulated)",
                  file=sys.stderr, flush=True)
    return history


def _build(config: str, options: dict[str, tuple[str, object]]) -> tuple[ArmModel, str]:
    """Build the model, passing only the options the user gave; refuse ones it cannot take."""
    root = Section.from_file(config)
    kind = root.string("model", allowed=MODEL_KINDS)
    accepted = inspect.signature(importlib.import_module(f"bha_ros.model.{kind}").from_config).parameters
    overrides = {}
    for option, (name, value) in options.items():
        if value is None:
            continue
        if name not in accepted:
            raise BhaError(f"{option} is not available for the {kind} model")
        overrides[name] = value
    return build_model(config, **overrides), kind


def _gravity_override(args: argparse.Namespace) -> dict[str, tuple[str, object]]:
    return {"--no-gravity": ("gravity", False)} if args.no_gravity else {}


def _pressures_pa(args: argparse.Namespace, rest: ArmSnapshot) -> np.ndarray:
    if args.pressures_bar is None:
        return np.asarray(rest.pressures_pa, dtype=float)
    bars = np.asarray(args.pressures_bar, dtype=float)
    if not np.all(np.isfinite(bars)):
        raise BhaError(f"--pressures-bar must be finite numbers, got {args.pressures_bar}")
    return bars * PA_PER_BAR


def _with_end_effector(args: argparse.Namespace, model: ArmModel, kind: str, bellows_pa: np.ndarray) -> np.ndarray:
    """The bellows pressures, followed by the rotation and gripper channels' (Pa) if the
    model has them (then always eight, 0 Pa where not given)."""
    given = {"--rotation-bar": args.rotation_bar, "--gripper-bar": args.gripper_bar}
    if len(getattr(model, "channel_names", ())) != len(CHANNEL_NAMES):
        for option, value in given.items():
            if value is not None:
                raise BhaError(f"{option} is not available for the {kind} model: it has only its two bending "
                               "sections (the rotation section and the gripper are the full model's, config/arm.yaml)")
        return bellows_pa
    high_bar = model.pressure_range_pa[1] / PA_PER_BAR
    for option, value in given.items():
        if value is not None and not (math.isfinite(value) and 0.0 <= value <= high_bar):
            raise BhaError(f"{option} {value:g} not allowed: must be 0 to {high_bar:g} bar gauge")
    extra = [0.0 if v is None else v * PA_PER_BAR for v in given.values()]
    return np.concatenate([np.asarray(bellows_pa, dtype=float), extra])


def _end_effector_json(snap: ArmSnapshot) -> dict:
    """The snapshot's end effector for the JSON output ({} without one)."""
    if not snap.end_effector_state.size:
        return {}
    angle, rate, opening, opening_rate = snap.end_effector_state.tolist()
    return {"end_effector": {"rotation_angle_rad": angle, "rotation_rate_rad_s": rate, "gripper_position_m": opening,
                             "gripper_rate_m_s": opening_rate,
                             "pressures_pa": dict(zip(CHANNEL_NAMES[-2:], snap.end_effector_pressures_pa.tolist())),
                             "gripper_pose": snap.gripper_pose.tolist(), "payload_kg": snap.payload_kg}}


def _print_end_effector(snap: ArmSnapshot, prefix: str = "") -> None:
    if not snap.end_effector_state.size:
        return
    angle, _, opening, _ = snap.end_effector_state
    rot_pa, grip_pa = snap.end_effector_pressures_pa
    print(f"  {prefix}rotation joint: {angle:.6f} rad ({math.degrees(angle):.2f} deg) at {rot_pa:g} Pa")
    print(f"  {prefix}gripper opening: {opening:.6f} m at {grip_pa:g} Pa")
    print(f"  {prefix}gripper centre (m): " + _vector_text(snap.gripper_pose[:3]))


def _tip_wrench(args: argparse.Namespace) -> np.ndarray | None:
    if args.tip_force is None:
        return None
    force = np.asarray(args.tip_force, dtype=float)
    if not np.all(np.isfinite(force)):
        raise BhaError(f"--tip-force must be finite numbers (N), got {args.tip_force}")
    return np.concatenate([force, np.zeros(3)])


def _snapshot_json(model: ArmModel, snap: ArmSnapshot) -> dict:
    return {"pressures_pa": snap.pressures_pa.tolist(), "tip": snap.tip_position_m.tolist(),
            "tip_quaternion": snap.tip_quaternion.tolist(),
            "plate_poses": snap.plate_poses.tolist(),
            "bellows": {name: nodes.tolist() for name, nodes in zip(model.bellows_names, snap.node_positions_m)},
            "bellows_lengths_m": snap.bellows_lengths_m.tolist(), **_end_effector_json(snap), **snap.extra}


def _write_csv(path: Path, time_s: np.ndarray, tip: np.ndarray, end_effector: np.ndarray | None) -> None:
    """time and tip per step; the joint angle and gripper opening too if there are any."""
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        extra = ["rotation_angle_rad", "gripper_position_m"] if end_effector is not None else []
        writer.writerow(["time_s", "tip_x_m", "tip_y_m", "tip_z_m", *extra])
        for k, (t, (x, y, z)) in enumerate(zip(time_s, tip)):
            tail = [] if end_effector is None else [f"{v:.9e}" for v in end_effector[k]]
            writer.writerow([f"{t:.6f}", f"{x:.9e}", f"{y:.9e}", f"{z:.9e}", *tail])


def _pressure_text(pressures_pa: np.ndarray) -> str:
    p = np.asarray(pressures_pa, dtype=float)
    text = f"s1 {'/'.join(f'{v:g}' for v in p[:3])} Pa, s2 {'/'.join(f'{v:g}' for v in p[3:6])} Pa"
    if len(p) == len(CHANNEL_NAMES):
        text += f", rotation {p[6]:g} Pa, gripper {p[7]:g} Pa"
    return text


def _vector_text(values: np.ndarray) -> str:
    return " ".join(f"{v: .6f}" for v in values)


def _print_json(data: dict) -> None:
    print(json.dumps(data))
