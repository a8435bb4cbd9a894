"""The `gateway_watchdog` executable: the command line of the gateway's independent watchdog
(bha_ros.supervision.deadman, which holds what it does)."""
from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from bha_ros.can.bus_options import bus_settings
from bha_ros.cli_args import add_bus_options
from bha_ros.errors import BhaError
from bha_ros.supervision import deadman


def main(argv: Sequence[str] | None = None) -> int:
    """`gateway_watchdog --port P [--can-config F] [--interface I] [--channel C]`."""
    parser = argparse.ArgumentParser(prog="gateway_watchdog", description=deadman.__doc__.split("\n\n")[0])
    parser.add_argument("--port", type=int, required=True, help="UDP port on 127.0.0.1 the gateway beats to")
    parser.add_argument("--timeout", type=float, default=deadman.DEFAULT_TIMEOUT_S,
                        help=f"vent after this long without a beat, s (default {deadman.DEFAULT_TIMEOUT_S})")
    add_bus_options(parser)
    args = parser.parse_args(argv)

    def say(text: str) -> None:
        print(f"[gateway_watchdog] {text}", file=sys.stderr, flush=True)

    try:
        if not 0 < args.timeout <= 1.0:
            raise BhaError(f"--timeout {args.timeout}: must be in (0, 1] s (the terminal must be vented "
                           "within 1.5 s of the gateway's last beat)")
        settings = bus_settings(args.can_config, args.interface, args.channel)
    except BhaError as exc:
        say(f"error: {exc}")
        return 2

    def vent() -> tuple[bool, str]:
        from bha_ros.can.failsafe import failsafe_vent

        report = failsafe_vent(settings)
        return report.ok, report.describe()

    import signal

    stopping = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stopping.append(True))
    try:
        return deadman.serve(args.port, vent, args.timeout, say, stop=lambda: bool(stopping))
    except OSError as exc:
        say(f"error: cannot listen on {deadman.LOOPBACK}:{args.port}: {exc.strerror}")
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
