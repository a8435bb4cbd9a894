"""`bha can`: encode, decode and watch valve-terminal frames, for people debugging hardware.

Frames are written candump style, ``ID#HEX`` (e.g. ``601#1FE0``); ``encode`` works on
terminal channels 1..8 directly (no channel map), ``decode`` and ``monitor`` print the
command and values each frame carries; ``monitor`` names each channel's value by the channel
map of its --can-config (``ch7/rotation=300``: channels 5-8 in the 0x3E/0x4E group frames).
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from dataclasses import replace

from bha_ros.can.bus_options import bus_settings
from bha_ros.can.codec import (
    ChannelCode,
    Command,
    decode_reply,
    decode_request,
    encode_get_pressures,
    encode_set_pressures,
    encode_simple,
    split_command_byte,
)
from bha_ros.can.settings import DEFAULT_REQUEST_ID, MAX_STANDARD_ID, CanSettings
from bha_ros.can.traffic import TrafficDecoder, describe_reply_candidates, format_frame, parse_frame, run_monitor
from bha_ros.can.transport import open_bus
from bha_ros.cli_args import add_bus_options
from bha_ros.errors import BhaError


def _parse_id(text: str) -> int:
    try:
        value = int(text, 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an id (e.g. 0x601)") from None
    if not 0 <= value <= MAX_STANDARD_ID:
        raise argparse.ArgumentTypeError(f"{text!r} is not a standard id (0..0x7FF)")
    return value


def _parse_byte(text: str) -> int:
    try:
        value = int(text, 16)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a hex byte (e.g. 3D)") from None
    if not 0 <= value <= 0xFF:
        raise argparse.ArgumentTypeError(f"{text!r} is not one byte (00..FF)")
    return value


def _parse_mbar(texts: Sequence[str]) -> list[int]:
    values = []
    for channel, text in enumerate(texts, start=1):
        try:
            values.append(int(text))
        except ValueError:
            raise BhaError(f"--mbar value for terminal channel {channel} is {text!r}: "
                           f"must be an integer number of mbar") from None
    return values


def _encode(args: argparse.Namespace) -> int:
    frames: tuple[bytes, ...]
    if args.what == "set-pressure":
        frames = encode_set_pressures(_parse_mbar(args.mbar))
    elif args.what == "get-pressure":
        frames = encode_get_pressures()
    elif args.what == "start-closed-loop":
        frames = (encode_simple(Command.START_CLOSED_LOOP, ChannelCode.ALL),)
    else:
        frames = (encode_simple(Command.STOP_CLOSED_LOOP, ChannelCode.ALL),)
    for frame in frames:
        print(format_frame(args.request_id, frame))
    return 0


def _decode(args: argparse.Namespace) -> int:
    arbitration_id, data = parse_frame(args.frame)
    head = format_frame(arbitration_id, data)
    if arbitration_id == args.request_id:
        print(f"{head}  request: {decode_request(data).describe()}")
    elif args.reply_to is not None:
        split_command_byte(args.reply_to)
        print(f"{head}  {decode_reply(args.reply_to, data).describe()}")
    else:
        readings = describe_reply_candidates(data)
        for reading in readings:
            print(f"{head}  {reading}")
        if len(readings) > 1:
            print("(ambiguous without the request: pass --reply-to BYTE0 of the request)")
    return 0


def monitor_settings(args: argparse.Namespace) -> CanSettings:
    """The bus of `bha can monitor`: its --can-config settings (the gateway's), with every
    option given on the command line in place of the file's value."""
    settings = bus_settings(args.can_config, args.interface, args.channel)
    given = {"bitrate": args.bitrate, "request_id": args.request_id, "reply_id": args.reply_id}
    return replace(settings, **{k: v for k, v in given.items() if v is not None})


def _monitor(args: argparse.Namespace) -> int:
    settings = monitor_settings(args)
    bus = open_bus(settings.interface, settings.channel, settings.bitrate)
    try:
        print(f"bha can monitor: listening on {settings.interface} {settings.channel} (settings from "
              f"{args.can_config or 'the installed config/can.yaml'}; Ctrl-C stops)", file=sys.stderr, flush=True)
        run_monitor(bus, TrafficDecoder(settings.request_id, settings.reply_id, settings.channel_map), sys.stdout,
                    duration_s=args.duration, count=args.count)
    except KeyboardInterrupt:
        pass  # Ctrl-C is the normal way to stop watching
    finally:
        bus.shutdown()
    return 0


def _failsafe_vent(args: argparse.Namespace) -> int:
    from bha_ros.can.failsafe import failsafe_vent

    settings = bus_settings(args.can_config, args.interface, args.channel)
    report = failsafe_vent(settings, settle_timeout_s=args.settle_timeout)
    where = f"{settings.interface}:{settings.channel}"
    print(f"bha can failsafe-vent ({where}): {report.describe()}", file=sys.stderr)
    return 0 if report.ok else 1


def _show_help(parser: argparse.ArgumentParser) -> Callable[[argparse.Namespace], int]:
    """Handler for a command given without its action: print that command's help."""
    def handler(_args: argparse.Namespace) -> int:
        parser.print_help()
        return 2
    return handler


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``bha can`` and its subcommands."""
    can_parser = subparsers.add_parser(
        "can", help="encode, decode and watch valve-terminal CAN frames",
        description="Encode, decode and watch frames of the Festo valve terminal (candump "
                    "style ID#HEX). Terminal channels 1..8, pressures in integer mbar.")
    can_parser.set_defaults(handler=_show_help(can_parser))
    actions = can_parser.add_subparsers(dest="can_command", metavar="ACTION")

    encode = actions.add_parser("encode", help="print the request frames of a command")
    encode.set_defaults(handler=_show_help(encode))
    kinds = encode.add_subparsers(dest="what", metavar="REQUEST")
    set_p = kinds.add_parser("set-pressure", help="group set frames for terminal channels 1..8")
    set_p.add_argument("--mbar", nargs=8, required=True, metavar="V",
                       help="set-points of terminal channels 1..8, integer mbar (-2047..2047)")
    for name, text in (("start-closed-loop", "start the terminal's closed loop (all channels)"),
                       ("stop-closed-loop", "stop the terminal's closed loop (all channels)"),
                       ("get-pressure", "group get frames for terminal channels 1..8")):
        kinds.add_parser(name, help=text)
    for sub in kinds.choices.values():
        sub.add_argument("--request-id", type=_parse_id, default=DEFAULT_REQUEST_ID,
                         help="request id to print (default 0x601)")
        sub.set_defaults(handler=_encode)

    decode = actions.add_parser("decode", help="print what a frame carries")
    decode.add_argument("frame", help="candump-style frame ID#HEX, e.g. 601#1FE0")
    decode.add_argument("--request-id", type=_parse_id, default=DEFAULT_REQUEST_ID,
                        help="id of host requests (default 0x601); other ids decode as replies")
    decode.add_argument("--reply-to", type=_parse_byte, metavar="BYTE0",
                        help="byte 0 of the request a reply answers, hex (e.g. 3D)")
    decode.set_defaults(handler=_decode)

    monitor = actions.add_parser(
        "monitor", help="print decoded traffic on a bus (Ctrl-C stops)",
        description="Print every frame on the bus, decoded, each pressure value with its terminal channel "
                    "and the arm channel the channel map wires to it (ch7/rotation=300 mbar). Bus, ids and "
                    "channel map come from --can-config (default: the installed config/can.yaml, which "
                    "pressure_command reads too); an option given here replaces its value.")
    add_bus_options(monitor)
    monitor.add_argument("--bitrate", type=int, default=None,
                         help="bit/s (default: from --can-config; socketcan takes it from `ip link`)")
    monitor.add_argument("--request-id", type=_parse_id, default=None,
                         help="id of host requests (default: from --can-config)")
    monitor.add_argument("--reply-id", type=_parse_id, default=None,
                         help="id of terminal replies (default: from --can-config; there null = any other id)")
    monitor.add_argument("--duration", type=float, default=None, metavar="S",
                         help="stop after S seconds (default: run until Ctrl-C)")
    monitor.add_argument("--count", type=int, default=None, metavar="N",
                         help="stop after N frames (default: no limit)")
    monitor.set_defaults(handler=_monitor)

    failsafe = actions.add_parser(
        "failsafe-vent", help="vent the terminal and stop its closed loop (after a gateway crash)",
        description="Last resort when the pressure_command gateway died without its clean stop: "
                    "command 0 mbar on every channel, wait until the read-back pressures have "
                    "fallen, stop the closed loop. Not slew-limited. Exit status 1 if any step "
                    "failed. `bha bringup` and the launch file run it by themselves.")
    add_bus_options(failsafe)
    failsafe.add_argument("--settle-timeout", type=float, default=2.0, metavar="S",
                          help="longest wait for the pressures to fall, s (default 2)")
    failsafe.set_defaults(handler=_failsafe_vent)
