"""`bha can`: encode prints the hand-computed frames, decode explains frames, bad input is a
one-line error, monitor prints decoded traffic and stops cleanly on Ctrl-C."""
import io
import os
import select
import signal
import subprocess
import sys
import threading
import uuid
from pathlib import Path

import can
import pytest

from bha_ros import cli
from bha_ros.can.channel_map import DEFAULT_CHANNEL_MAP, ChannelMap
from bha_ros.can.codec import ChannelCode, encode_group_get, encode_group_set, encode_reply
from bha_ros.can.emulator import ValveTerminalEmulator
from bha_ros.can.traffic import TrafficDecoder, parse_frame, run_monitor
from bha_ros.can.transport import CanTransport, ValveTerminalClient
from bha_ros.errors import BhaError

ROOT = Path(__file__).resolve().parents[1]
# Runs the real `bha` entry point (which loads only the `can` group for a `can` command).
BHA_CAN = "import sys, bha_ros.cli as c; sys.exit(c.main(sys.argv[1:]))"


@pytest.fixture
def bha(capsys):
    def run(*argv):
        code = cli.main(list(argv))
        out, err = capsys.readouterr()
        return code, out, err
    return run


def test_can_group_is_part_of_the_bha_command():
    # The real entry point, as a user runs it (nothing patched).
    out = subprocess.run([sys.executable, "-m", "bha_ros", "can", "encode", "start-closed-loop"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout == "601#1FE0\n"


def test_encode_set_pressure_prints_both_group_frames(bha):
    # Frames worked out by hand in test_can_codec.py (1500 on channel 1; -1, 2047, -2047, 100).
    code, out, _ = bha("can", "encode", "set-pressure", "--mbar", "1500", "0", "0", "0",
                       "-1", "2047", "-2047", "100")
    assert code == 0
    assert out == "601#3D5DC000000000A5\n601#3E8017FFFFF064D8\n"


def test_encode_simple_and_get(bha):
    assert bha("can", "encode", "start-closed-loop")[1] == "601#1FE0\n"
    assert bha("can", "encode", "stop-closed-loop")[1] == "601#2FD0\n"
    assert bha("can", "encode", "get-pressure")[1] == "601#4D000000000000B2\n601#4E000000000000B1\n"


def test_decode_request_and_reply(bha):
    code, out, _ = bha("can", "decode", "601#3E8017FFFFF064D8")
    assert code == 0
    assert out.strip() == ("601#3E8017FFFFF064D8  request: set-pressure channels 5-8 (0x3E): "
                           "ch5=-1 ch6=2047 ch7=-2047 ch8=100 mbar")
    out = bha("can", "decode", "581#C23D", "--reply-to", "3D")[1]
    assert out.strip() == "581#C23D  error reply to set-pressure channels 1-4 (0x3D)"
    out = bha("can", "decode", "581#1F.E0")[1]
    assert out.strip() == "581#1FE0  reply to start-closed-loop channels 1-8 (0x1F)"


def test_decode_lists_both_readings_when_ambiguous(bha):
    # 0xC2 is also calibration-c channel 2, so C23D is an echo of 0xC2 or an error reply to 0x3D.
    out = bha("can", "decode", "581#C23D")[1].splitlines()
    assert out[0].endswith("reply to calibration-c channel 2 (0xC2)")
    assert out[1].endswith("error reply to set-pressure channels 1-4 (0x3D)")
    assert "--reply-to" in out[2]


@pytest.mark.parametrize("argv, message", [
    (("decode", "601#3G"), "is not hexadecimal bytes"),
    (("decode", "6013D"), "expected ID#HEX"),
    (("decode", "601#3D5"), "odd number of hex digits"),
    (("decode", "12345678#1FE0"), "not a standard 11-bit id"),
    (("decode", "601#3D5DC000000000A4"), "sum to 0xFE"),
    (("decode", "601#0FF0"), "0x0 is not a command code"),
    (("decode", "601#3D5DC000000000A500"), "9 data bytes"),
    (("encode", "set-pressure", "--mbar", "1.5", "0", "0", "0", "0", "0", "0", "0"),
     "terminal channel 1 is '1.5': must be an integer"),
    (("encode", "set-pressure", "--mbar", "0", "0", "0", "0", "0", "0", "0", "2048"),
     "terminal channel 8 = 2048 mbar is outside the wire range"),
    (("monitor", "--interface", "no-such-interface", "--channel", "x"),
     "cannot open CAN interface 'no-such-interface'"),
])
def test_bad_input_is_one_line_error(bha, argv, message):
    code, out, err = bha("can", *argv)
    assert code == 2 and out == ""
    assert err.startswith("bha: error: ") and err.count("\n") == 1
    assert message in err


def test_parse_frame_refuses_remote_frames():
    with pytest.raises(BhaError, match="remote frames"):
        parse_frame("601#R")


def test_monitor_decodes_live_traffic():
    channel = f"mon-{uuid.uuid4().hex}"
    monitor_bus = can.Bus(interface="virtual", channel=channel)  # listening before traffic
    try:
        with ValveTerminalEmulator(channel, time_constant_s=0.0), \
                ValveTerminalClient(CanTransport("virtual", channel), reply_timeout_s=1.0,
                                    start_timeout_s=1.0) as client:
            client.start_closed_loop()
            client.set_pressures_mbar([1500, 0, 0, 0, 0, 0, 0, 0])
        out = io.StringIO()
        shown = run_monitor(monitor_bus, TrafficDecoder(), out, duration_s=5.0, count=16)
    finally:
        monitor_bus.shutdown()
    lines = [line.split("  ", 1)[1] for line in out.getvalue().splitlines()]
    # start, 2 sets, then the close: vent (2 sets), one read-back (2 gets: the emulator's valves
    # jump, so it is already down) and stop; each with its reply
    assert shown == 16
    assert lines[0] == "601#1FE0  request: start-closed-loop channels 1-8 (0x1F)"
    assert lines[1] == "581#1FE0  reply to start-closed-loop channels 1-8 (0x1F)"
    assert lines[2].startswith("601#3D5DC000000000A5  request: set-pressure channels 1-4")
    assert lines[3] == ("581#3D5DC000000000A5  reply to set-pressure channels 1-4 (0x3D): "
                        "ch1=1500 ch2=0 ch3=0 ch4=0 mbar")
    assert lines[-6].startswith("601#4D") and "request: get-pressure channels 1-4" in lines[-6]
    assert lines[-4].startswith("601#4E") and "request: get-pressure channels 5-8" in lines[-4]
    assert lines[-2] == "601#2FD0  request: stop-closed-loop channels 1-8 (0x2F)"


def test_traffic_decoder_reports_invalid_frames():
    decoder = TrafficDecoder()
    assert decoder.describe(0x601, bytes.fromhex("1FE1")).startswith("601#1FE1  invalid: ")
    assert "not a valve-terminal id" in TrafficDecoder(reply_id=0x581).describe(0x123, b"\x01")


def test_monitor_command_runs_for_a_duration(bha):
    code, out, err = bha("can", "monitor", "--interface", "virtual",
                         "--channel", f"mon-{uuid.uuid4().hex}", "--duration", "0.3")
    assert code == 0 and out == ""
    assert "listening on virtual" in err


def test_monitor_stops_cleanly_on_ctrl_c():
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen([sys.executable, "-c", BHA_CAN, "can", "monitor", "--interface",
                             "virtual", "--channel", "ctrl-c"], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ready, _, _ = select.select([proc.stderr], [], [], 30.0)
        assert ready, "monitor did not start within 30 s"
        assert "listening on virtual ctrl-c" in proc.stderr.readline()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert "Traceback" not in err


def _monitor_args(*argv: str):
    from bha_ros.cli import build_parser

    return build_parser().parse_args(["can", "monitor", *argv])


def test_monitor_takes_bus_and_ids_from_the_installed_can_yaml():
    from bha_ros.can.settings import load_can_settings
    from bha_ros.subcommands.can import monitor_settings

    settings = monitor_settings(_monitor_args())
    repo = load_can_settings(ROOT / "config" / "can.yaml")
    keys = ("interface", "channel", "bitrate", "request_id", "reply_id")
    assert [getattr(settings, k) for k in keys] == [getattr(repo, k) for k in keys]
    overridden = monitor_settings(_monitor_args("--channel", "can1", "--reply-id", "0x581"))
    assert (overridden.interface, overridden.channel, overridden.reply_id) == (settings.interface, "can1", 0x581)


def test_monitor_without_interface_and_channel_listens_where_the_config_says(bha, tmp_path):
    channel = f"mon-{uuid.uuid4().hex}"
    config = (ROOT / "config" / "can.yaml").read_text()
    config = config.replace("  interface: socketcan\n", "  interface: virtual\n").replace(
        "  channel: can0\n", f"  channel: {channel}\n")
    (tmp_path / "can.yaml").write_text(config)
    code, out, err = bha("can", "monitor", "--can-config", str(tmp_path / "can.yaml"), "--duration", "0.3")
    assert code == 0 and out == ""
    assert f"listening on virtual {channel} (settings from {tmp_path / 'can.yaml'}" in err


def test_monitor_with_a_bad_config_is_one_line_error(bha, tmp_path):
    code, out, err = bha("can", "monitor", "--can-config", str(tmp_path / "missing.yaml"))
    assert code == 2 and err.startswith("bha: error: ") and err.count("\n") == 1 and "missing.yaml" in err


def test_monitor_names_channels_five_to_eight_by_the_channel_map():
    without_gripper = {name: ch for name, ch in DEFAULT_CHANNEL_MAP.items() if name != "gripper"}
    decoder = TrafficDecoder(reply_id=0x581, channel_map=ChannelMap(without_gripper))
    request = encode_group_set(ChannelCode.CHANNELS_5_8, [10, 20, 300, 0])
    assert decoder.describe(0x601, request).endswith(
        "request: set-pressure channels 5-8 (0x3E): ch5/s2_b2=10 ch6/s2_b3=20 ch7/rotation=300 ch8=0 mbar")
    decoder.describe(0x601, encode_group_get(ChannelCode.CHANNELS_5_8))
    reply = encode_reply(0x4E, values_mbar=[11, 21, 290, 0])
    assert decoder.describe(0x581, reply).endswith(
        "reply to get-pressure channels 5-8 (0x4E): ch5/s2_b2=11 ch6/s2_b3=21 ch7/rotation=290 ch8=0 mbar")


def test_monitor_command_shows_rotation_and_gripper_from_the_installed_map(bha):
    channel = f"mon-{uuid.uuid4().hex}"
    result = {}
    watcher = threading.Thread(target=lambda: result.update(zip(("code", "out", "err"), bha(
        "can", "monitor", "--interface", "virtual", "--channel", channel, "--count", "1", "--duration", "20"))))
    watcher.start()
    sender = can.Bus(interface="virtual", channel=channel)
    try:
        frame = encode_group_set(ChannelCode.CHANNELS_5_8, [0, 0, 700, 350])
        while watcher.is_alive():  # until the monitor listens and has shown the frame
            sender.send(can.Message(arbitration_id=0x601, data=frame, is_extended_id=False))
            watcher.join(0.2)
    finally:
        sender.shutdown()
    assert result["code"] == 0
    assert "ch7/rotation=700 ch8/gripper=350 mbar" in result["out"]

