"""docs/figures/paper_vs_seed.png: the seed paper's scenario (Behl et al., IMAACA 2012,
pp. 247-252: Table 1 pressures, flows and plate forces; 1 s from rest, as its Fig. 4 and
Fig. 5) on the `paper` model, next to the ~0.60 s cycle the seed reports ("assumed", Sec. 4).

Left: tip x against time, as configured and with the axial term counted once per section
(pressures / 3, flows / sqrt 3: every axial force / 3), the reading that reproduces 0.60 s
(docs/validation.md); the seed's cycle is drawn as a bar. Right: the six backbones over one
cycle of the configured model (the seed's Fig. 5). Prints the periods as JSON.

    python scripts/figure_paper_vs_seed.py [--out docs/figures/paper_vs_seed.png]
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from bha_ros.analysis.signal import dominant_period_s
from bha_ros.model.build import build_model
from bha_ros.model.paper import PaperModel

ROOT = Path(__file__).resolve().parents[1]
SEED_PERIOD_S = 0.60  # the cycle the seed "assumed" (Behl et al. 2012, Sec. 4, p. 252)
RUN_S = 1.0  # the seed's simulated time
FRAMES = 6


def _run(model: PaperModel) -> tuple[np.ndarray, np.ndarray, list]:
    """Time, tip (n, 3) and every snapshot of a 1 s run from rest under the configured loads."""
    snaps = [model.reset()]
    p = snaps[0].pressures_pa
    snaps += [model.step(p) for _ in range(int(round(RUN_S / model.dt_s)))]
    return np.array([s.time_s for s in snaps]), np.array([s.tip_position_m for s in snaps]), snaps


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "figures" / "paper_vs_seed.png")
    args = parser.parse_args(argv)

    configured = build_model(ROOT / "config" / "paper.yaml")
    assert isinstance(configured, PaperModel), "config/paper.yaml must be a `model: paper` config"
    params = configured.params
    third = PaperModel(replace(params, pressures_pa=params.pressures_pa / 3.0,
                               flow_velocities_m_s=params.flow_velocities_m_s / math.sqrt(3.0)))
    f1 = {"configured": configured.modes(1)[0], "axial_third": third.modes(1)[0]}
    t, tip, snaps = _run(configured)
    t3, tip3, _ = _run(third)
    measured = {"configured": dominant_period_s(t, tip[:, 0]), "axial_third": dominant_period_s(t3, tip3[:, 0])}

    fig = Figure(figsize=(11.0, 4.6))
    FigureCanvasAgg(fig)
    ax, bx = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.6, 1.0]})
    ax.plot(t, 1e3 * tip[:, 0], label=f"paper model as configured: period {1 / f1['configured']:.3f} s")
    ax.plot(t3, 1e3 * tip3[:, 0], "--",
            label=f"axial term once per section: period {1 / f1['axial_third']:.3f} s")
    low = 1e3 * min(tip[:, 0].min(), tip3[:, 0].min())
    ax.plot([0.0, SEED_PERIOD_S], [low * 1.08] * 2, "k-", lw=3,
            label=f"the seed's reported cycle, {SEED_PERIOD_S:.2f} s")
    ax.plot([0.0, 1 / f1["configured"]], [low * 1.16] * 2, "C0-", lw=3, label="the configured model's cycle")
    ax.set(xlabel="time (s)", ylabel="tip x (mm)", xlim=(0, RUN_S),
           title="Tip response, seed scenario (Table 1), 1 s from rest")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)

    period = 1 / f1["configured"]
    picks = [int(round(k * period / FRAMES / configured.dt_s)) for k in range(FRAMES)]
    for k, colour in zip(picks, np.linspace(0.15, 0.85, FRAMES)):
        snap = snaps[k]
        for i, nodes in enumerate(snap.node_positions_m):
            bx.plot(1e3 * nodes[:, 0], 1e3 * nodes[:, 2], color=(colour, 0.2, 1 - colour), lw=1,
                    label=f"t = {snap.time_s:.3f} s" if i == 0 else None)
    bx.set(xlabel="x (mm)", ylabel="z (mm)", title=f"Backbones over one cycle ({period:.3f} s)")
    bx.set_aspect("equal")
    bx.grid(alpha=0.3)
    bx.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(json.dumps({"figure": str(args.out), "seed_reported_period_s": SEED_PERIOD_S,
                      "period_from_f1_s": {k: 1 / v for k, v in f1.items()},
                      "dominant_period_over_1s_s": measured}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
