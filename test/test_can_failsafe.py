"""The failsafe vent (bha_ros.can.failsafe, `bha can failsafe-vent`) against the emulator on
python-can's in-process virtual bus: a pressurised terminal ends vented with its loop off."""
from __future__ import annotations

import uuid

import pytest

from bha_ros.can.emulator import ValveTerminalEmulator
from bha_ros.can.failsafe import failsafe_vent
from bha_ros.can.settings import CanSettings
from bha_ros.can.transport import DEFAULT_VENTED_BELOW_MBAR, ValveTerminalClient
from bha_ros.cli import main as bha
from waiting import wait_until

REPLY_ID = 0x581


@pytest.fixture
def pressurised():
    """An emulated terminal left as a dead gateway leaves it: loop on, 1.5 bar on channel 1,
    1.2 bar on 6, the end effector's rotation (7) and gripper (8) at 0.9 and 0.7 bar. A slow
    valve (0.2 s) so that stopping the loop early would trap the air."""
    channel = f"bha-failsafe-{uuid.uuid4().hex[:8]}"
    settings = CanSettings(interface="virtual", channel=channel, reply_id=REPLY_ID)
    with ValveTerminalEmulator(channel, reply_id=REPLY_ID, time_constant_s=0.2) as emulator:
        gateway = ValveTerminalClient.from_settings(settings)
        gateway.start_closed_loop()
        gateway.set_pressures_mbar([1500, 0, 0, 0, 0, 1200, 900, 700])
        gateway.transport.close()  # dies without its clean stop: no vent, loop stays on
        wait_until(lambda: emulator.pressures_mbar()[0] > 1400 and emulator.pressures_mbar()[7] > 650, 10,
                   "channel 1 above 1.4 bar, channel 8 above 0.65 bar")
        yield emulator, settings


def test_failsafe_vents_waits_for_the_pressure_and_stops_the_loop(pressurised):
    emulator, settings = pressurised
    report = failsafe_vent(settings)
    assert report.ok, report.describe()
    assert emulator.setpoints_mbar == [0] * 8
    assert not emulator.closed_loop
    # The loop stopped only once the air was out: the held pressures are the vented ones.
    assert max(emulator.pressures_mbar()) <= DEFAULT_VENTED_BELOW_MBAR + 0.5  # read-back is rounded to 1 mbar
    assert max(report.pressures_mbar) <= DEFAULT_VENTED_BELOW_MBAR


def test_failsafe_without_a_terminal_reports_every_failure():
    settings = CanSettings(interface="virtual", channel=f"bha-none-{uuid.uuid4().hex[:8]}",
                           reply_id=REPLY_ID, retries=0)
    report = failsafe_vent(settings, settle_timeout_s=0.2)
    assert not report.ok
    assert not (report.vent_sent or report.vented or report.closed_loop_stopped)
    assert "no reply" in report.describe() and "stop closed loop" in report.describe()


def test_failsafe_vent_command(pressurised, capsys):
    emulator, settings = pressurised
    assert bha(["can", "failsafe-vent", "--interface", "virtual", "--channel", settings.channel]) == 0
    err = capsys.readouterr().err
    assert f"virtual:{settings.channel}" in err and "closed loop stopped" in err
    assert not emulator.closed_loop and emulator.setpoints_mbar == [0] * 8


def test_failsafe_vent_command_fails_without_a_terminal(capsys):
    code = bha(["can", "failsafe-vent", "--interface", "virtual", "--channel", "bha-nobody",
                "--settle-timeout", "0.1"])
    assert code == 1
    assert "NOT sent" in capsys.readouterr().err
