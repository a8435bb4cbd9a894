"""`bha workspace`: sample the bellows pressure box and plot the `full` model's reachable
tip set (CSV, PNG and a JSON summary)."""
from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

from bha_ros.cli_args import add_config, add_quiet
from bha_ros.errors import BhaError
from bha_ros.paths import make_output_dir
from bha_ros.progress import plain_warnings

_MAX_SAMPLES = 20000


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "workspace", help="reachable tip set of the full model over 0 to the maximum pressure",
        description="Solve the static tip position of the full model at samples of the six-bellows "
                    "pressure box [0, pressure_max]^6 (its 64 corners, then a scrambled Sobol "
                    "sequence), each from the rest pose, with gravity; write workspace.csv and "
                    "workspace.png to --out and print a JSON summary.")
    add_config(parser, help="a `model: full` config, e.g. config/arm.yaml")
    parser.add_argument("--samples", type=int, default=320, metavar="N",
                        help="pressure samples (default 320: the 64 corners and 2^8 Sobol points; 64 + a power "
                             "of two covers the box most evenly)")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the Sobol sequence (default 0)")
    parser.add_argument("--no-gravity", action="store_true", help="switch gravity off")
    parser.add_argument("--out", default="out/workspace", metavar="DIR", help="output folder (default out/workspace)")
    add_quiet(parser)
    parser.set_defaults(handler=run_workspace)


def run_workspace(args: argparse.Namespace) -> int:
    from bha_ros.analysis.workspace_plot import plot_workspace
    from bha_ros.config_file import Section
    from bha_ros.model.full import FullArmModel, from_config, workspace

    if not 1 <= args.samples <= _MAX_SAMPLES:
        raise BhaError(f"--samples {args.samples} not allowed: must be 1 to {_MAX_SAMPLES}")
    root = Section.from_file(args.config)
    kind = root.string("model")
    if kind != "full":
        raise BhaError(f"{args.config}: model is {kind!r}; `bha workspace` needs a `model: full` config")
    model: FullArmModel = from_config(root, gravity=False if args.no_gravity else None)
    out = make_output_dir(args.out)
    start = time.perf_counter()
    sobol = args.samples - workspace.CORNERS
    uneven = (f"the {sobol} Sobol samples after the {workspace.CORNERS} corners are not a power of two, so they "
              f"cover the pressure box a little less evenly (the tip set found is still right); "
              f"--samples 64 + 2^k (e.g. {workspace.CORNERS + 2 ** max(0, math.ceil(math.log2(max(sobol, 1))))}) "
              f"covers it evenly")
    with plain_warnings("workspace", {r"Sobol' points require n to be a power of 2": uneven}):
        ws = workspace.sample_workspace(model, args.samples, args.seed, quiet=args.quiet)
    elapsed = time.perf_counter() - start
    csv_path = out / "workspace.csv"
    workspace.write_csv(ws, csv_path)
    png = plot_workspace(ws.tip_m[ws.stable], out / "workspace.png",
                         f"Reachable tip set, {Path(args.config).name}, {args.samples} samples of 0-"
                         f"{model.params.max_pressure_pa / 1e5:g} bar")
    summary = {"config": str(args.config), "seed": args.seed, "gravity": not args.no_gravity,
               "wall_s": round(elapsed, 3), **ws.summary(),
               "files": {"csv": str(csv_path), "plot": str(png)}}
    print(json.dumps(summary, indent=2))
    return 0
