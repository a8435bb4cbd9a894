"""`bha bag info|export` and `bha plot`: looking into bags without ROS."""
from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path

from bha_ros.bag.check import check_bag, format_check
from bha_ros.bag.errors import BagError
from bha_ros.bag.export import export_csv
from bha_ros.bag.info import bag_info, format_info
from bha_ros.bag.reader import BagReader
from bha_ros.cli_args import add_json

_RECOVER_HELP = (
    "read the MCAP file(s) front to back instead of trusting metadata.yaml and the MCAP "
    "summary: for a bag whose recorder was killed (reads up to the last complete chunk)"
)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `bag` (with `info`, `export`) and `plot` to the `bha` command."""
    bag = subparsers.add_parser(
        "bag", help="inspect and export rosbag2 bags (no ROS install needed)",
        description="Inspect and export rosbag2 bags (MCAP or sqlite3), ours or from `ros2 bag record`.",
    )
    bag_sub = bag.add_subparsers(dest="bag_command", metavar="BAG_COMMAND")
    bag.set_defaults(handler=lambda args: _missing_subcommand(bag))

    info = bag_sub.add_parser("info", help="topics, types, counts, duration (like `ros2 bag info`)")
    info.add_argument("bag", type=Path, help="bag directory (or a .mcap file)")
    info.add_argument("--recover", action="store_true", help=_RECOVER_HELP)
    info.add_argument("--check", action="store_true",
                      help="also read every chunk and compare it with its stored CRC; exit status 1 if any is "
                           "damaged (says which)")
    add_json(info, help="print the summary as JSON")
    info.set_defaults(handler=_info)

    export = bag_sub.add_parser("export", help="one topic as CSV, one column per numeric field")
    export.add_argument("bag", type=Path, help="bag directory (or a .mcap file)")
    export.add_argument("--topic", required=True, help="topic to export, e.g. /bha/tip_pose")
    export.add_argument("--csv", required=True, type=Path, dest="csv_path", help="output CSV file")
    export.add_argument("--force", action="store_true", help="replace the CSV file if it exists")
    export.add_argument("--recover", action="store_true", help=_RECOVER_HELP)
    export.set_defaults(handler=_export)

    plot = subparsers.add_parser(
        "plot", help="plots and summary.json from a recorded bag",
        description=(
            "Write tip_response.png, backbone.png, pressures.png, tracking.png (when tip targets "
            "were recorded) and summary.json for a bag of the bha topics (any namespace)."
        ),
    )
    plot.add_argument("bag", type=Path, help="bag directory (or a .mcap file)")
    plot.add_argument("--out", required=True, type=Path, help="output directory (created if missing)")
    plot.add_argument("--namespace", help="use the topics under this namespace (when the bag holds several arms)")
    plot.add_argument("--recover", action="store_true", help=_RECOVER_HELP)
    plot.set_defaults(handler=_plot)


def _missing_subcommand(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 2


def _info(args: argparse.Namespace) -> int:
    checks = check_bag(args.bag) if args.check else None
    try:
        with BagReader(args.bag, recover=args.recover) as bag:
            info = bag_info(bag)
    except BagError as exc:
        if checks is None or all(c.ok for c in checks):
            raise
        # The damage may be what keeps the bag from opening: show it, then why.
        print("\n".join(format_check(checks)))
        print(f"bha: error: {exc}", file=sys.stderr)
        return 1
    if checks is not None:
        info["check"] = [asdict(c) | {"ok": c.ok} for c in checks]
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        print("\n".join([format_info(info), *(format_check(checks) if checks is not None else [])]))
    return 0 if checks is None or all(c.ok for c in checks) else 1


def _export(args: argparse.Namespace) -> int:
    with BagReader(args.bag, recover=args.recover) as bag:
        rows = export_csv(bag, args.topic, args.csv_path, overwrite=args.force)
    print(f"wrote {rows} rows of {args.topic} to {args.csv_path}")
    return 0


def _plot(args: argparse.Namespace) -> int:
    # Imported here: matplotlib is slow to load and only this command needs it.
    from bha_ros.analysis.bag_report import plot_bag

    if args.out.exists() and not args.out.is_dir():
        raise BagError(f"--out {args.out} exists and is not a directory")
    with BagReader(args.bag, recover=args.recover) as bag:
        written, notes = plot_bag(bag, args.out, namespace=args.namespace)
    for note in notes:
        print(f"bha: note: {note}", file=sys.stderr)
    for path in written:
        print(path)
    return 0
