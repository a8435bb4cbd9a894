"""`bha identify --plot DIR`: predicted against measured, before and after the fit.

static.png: each settled hold's measured coordinate against the model's (a perfect model
lies on the diagonal); dynamic.png: the dynamic stretches in time; valve.png: one channel's
measured pressure against the valve model's. matplotlib's object API on Agg (no display).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from bha_ros.identify.pipeline import Result
from bha_ros.identify.recording import Recording
from bha_ros.identify.segments import delayed, valve_data
from bha_ros.identify.simulate import static_equilibria, time_response, valve_response
from bha_ros.model.full.params import FullParams

_DPI = 110


def _labels(measure: str) -> list[str]:
    return ["tip x", "tip y", "tip z"] if measure == "tip" else [f"bellows {i + 1} length" for i in range(6)]


def _pick(pred, measure: str) -> np.ndarray:
    return pred.tip_m if measure == "tip" else pred.bellows_lengths_m


def plot_fit(rec: Recording, start: FullParams, start_valve: tuple[float, float], result: Result,
             out_dir: Path, slew_rate_pa_s: float) -> list[Path]:
    """Write the plots of the stages that ran; returns their paths."""
    written = []
    stages = {s.stage for s in result.stages}
    if result.static_points and "static" in stages:
        written.append(_static(rec.measure, start, result, out_dir / "static.png"))
    if result.segments:
        written.append(_dynamic(rec.measure, start, result, out_dir / "dynamic.png"))
    if "valve" in stages:
        written.append(_valve(rec, start_valve, result.valve, out_dir / "valve.png", slew_rate_pa_s,
                              result.dead_time_s))
    return written


def _static(measure: str, start: FullParams, result: Result, path: Path) -> Path:
    p = np.array([pt.pressure_pa for pt in result.static_points])
    measured = np.array([pt.measured for pt in result.static_points])
    before = _pick(static_equilibria(start, p), measure)
    after = _pick(static_equilibria(result.params, p), measure)
    labels = _labels(measure)
    fig = Figure(figsize=(4.0 * len(labels), 4.0))
    FigureCanvasAgg(fig)
    for i, label in enumerate(labels):
        ax = fig.add_subplot(1, len(labels), i + 1)
        ax.plot(1e3 * measured[:, i], 1e3 * before[:, i], "x", color="tab:red", label="starting model")
        ax.plot(1e3 * measured[:, i], 1e3 * after[:, i], "o", mfc="none", color="tab:blue", label="fitted model")
        lo, hi = 1e3 * measured[:, i].min(), 1e3 * measured[:, i].max()
        ax.plot([lo, hi], [lo, hi], "k-", lw=0.8)
        ax.set_xlabel(f"measured {label}, mm")
        ax.set_ylabel(f"predicted {label}, mm")
        ax.grid(True, alpha=0.3)
    fig.axes[0].legend(loc="best")
    fig.suptitle(f"Settled holds ({len(measured)}): predicted against measured")
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)
    return path


def _dynamic(measure: str, start: FullParams, result: Result, path: Path) -> Path:
    labels = _labels(measure)[:3]
    fig = Figure(figsize=(10.0, 2.6 * len(labels)))
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(len(labels), 1, i + 1) for i in range(len(labels))]
    offset = 0.0
    for k, seg in enumerate(result.segments):
        u = np.vstack([seg.start_pa, seg.pressures_pa[1:]])
        before = _pick(time_response(start, u), measure)
        after = _pick(time_response(result.params, u), measure)
        t = seg.times_s - seg.times_s[0] + offset
        for i, ax in enumerate(axes):
            first = k == 0
            ax.plot(t, 1e3 * seg.measured[:, i], color="black", lw=1.0, label="measured" if first else None)
            ax.plot(t, 1e3 * before[:, i], color="tab:red", lw=0.8, ls="--", label="starting model" if first else None)
            ax.plot(t, 1e3 * after[:, i], color="tab:blue", lw=0.8, label="fitted model" if first else None)
            ax.axvline(offset, color="grey", lw=0.5)
        offset = t[-1] + seg.times_s[1] - seg.times_s[0]
    for i, ax in enumerate(axes):
        ax.set_ylabel(f"{labels[i]}, mm")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="upper right")
    axes[-1].set_xlabel("time within the dynamic stretches (placed end to end), s")
    fig.suptitle("Dynamic stretches: measured and simulated from the same pressures")
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)
    return path


def _valve(rec: Recording, start_valve, fitted_valve, path: Path, slew_rate_pa_s: float,
           dead_time_s: float) -> Path:
    commands, measured, p0, dt = valve_data(rec, slew_rate_pa_s)
    commands = delayed(commands, dead_time_s / dt)
    channel = int(np.argmax(np.ptp(measured, axis=0)))
    before = valve_response(start_valve, commands, dt, p0).valve_pressures()[:, channel]
    after = valve_response(fitted_valve, commands, dt, p0).valve_pressures()[:, channel]
    t = np.arange(len(measured)) * dt
    fig = Figure(figsize=(10.0, 4.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.plot(t, commands[:, channel] / 1e3, color="grey", lw=0.8, label="command")
    ax.plot(t, measured[:, channel] / 1e3, color="black", lw=1.0, label="measured")
    ax.plot(t, before / 1e3, color="tab:red", lw=0.8, ls="--", label=f"starting valve model (tau {start_valve[0]:g} s)")
    ax.plot(t, after / 1e3, color="tab:blue", lw=0.8, label=f"fitted valve model (tau {fitted_valve[0]:.4g} s)")
    ax.set_xlabel("time, s")
    ax.set_ylabel(f"pressure of channel {channel + 1}, kPa")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)
    return path
