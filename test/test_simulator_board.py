"""The simulator's board sensors and compressors over DDS (paper model: no end effector):
board_sensors carries the foil pot (raw, volts and the calibration's opening agree) and the
supply switch; set_compressors_enabled(false) holds every rising channel below its set-point
and reads low, true lets it rise again; eight-channel commands are taken, the end effector's
channels ignored with one warning."""
from __future__ import annotations

import numpy as np
import pytest
from std_srvs.srv import SetBool

from bha_msgs.msg import BellowsPressures, BoardSensors
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES
from bha_ros.sensors.calibration_file import load_foil_pot_calibration
from bha_ros.share import share_config
from ros_harness import NodeProcesses, Probe
from waiting import wait_until

pytestmark = pytest.mark.ros


def _command(names, pressures) -> BellowsPressures:
    return BellowsPressures(names=list(names), pressures=[float(v) for v in pressures])


def test_board_sensors_compressors_and_eight_channel_commands(ros_domain_id, tmp_path):
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.run("simulator", "-p", "model:=paper", "-p", "valve_time_constant:=0.02")
    probe = Probe(ros_domain_id)
    probe.subscribe(BoardSensors, "/bha/board_sensors")
    probe.subscribe(BellowsPressures, "/bha/pressure")
    command = probe.node.create_publisher(BellowsPressures, "/bha/sim/pressure_command", 10)
    try:
        wait_until(lambda: command.get_subscription_count() > 0 and len(probe.messages("/bha/board_sensors")) >= 3,
                   60, "simulator up")
        board = probe.last("/bha/board_sensors")
        cal = load_foil_pot_calibration(share_config("foil_pot.yaml"))
        assert board.compressors_enabled and not board.supply_pressure_low
        assert board.foil_pot_voltage == pytest.approx(board.foil_pot_raw_count * 5.0 / 1023)
        assert board.gripper_opening == pytest.approx(cal.opening_m(board.foil_pot_raw_count))
        assert abs(board.gripper_opening) < 3 * abs(cal.metres_per_volt) * cal.volts_per_count   # closed, noise
        assert list(probe.last("/bha/pressure").names) == list(BELLOWS_NAMES)   # the paper model's six

        # Eight channels: the bellows are taken, rotation/gripper ignored with a warning, once.
        eight = [0.4e5, 0, 0, 0, 0, 0, 0.5e5, 0.5e5]
        for _ in range(3):
            command.publish(_command(CHANNEL_NAMES, eight))
        wait_until(lambda: probe.last("/bha/pressure").pressures[0] > 0.39e5, 20, "s1_b1 at 0.4 bar")
        assert nodes.log("simulator").count("no end effector; ignored") == 1

        # Compressors off: switch low at once, a rising set-point is not reached, a falling one is.
        reply = probe.call(SetBool, "/bha/set_compressors_enabled", SetBool.Request(data=False))
        assert reply.success and "off" in reply.message
        probe.clear("/bha/board_sensors")
        wait_until(lambda: probe.messages("/bha/board_sensors"), 10, "board_sensors after switching off")
        assert all(m.supply_pressure_low and not m.compressors_enabled for m in probe.messages("/bha/board_sensors"))
        held = probe.last("/bha/pressure").pressures[0]
        command.publish(_command(BELLOWS_NAMES, [1.0e5, 0.3e5, 0, 0, 0, 0]))
        probe.clear("/bha/pressure")
        wait_until(lambda: len(probe.messages("/bha/pressure")) >= 50, 20, "0.5 s of pressure")
        assert max(m.pressures[0] for m in probe.messages("/bha/pressure")) <= held
        assert max(m.pressures[1] for m in probe.messages("/bha/pressure")) == 0.0

        reply = probe.call(SetBool, "/bha/set_compressors_enabled", SetBool.Request(data=True))
        assert reply.success
        wait_until(lambda: np.allclose(probe.last("/bha/pressure").pressures[:2], [1.0e5, 0.3e5], rtol=1e-3), 20,
                   "s1_b1 and s1_b2 rising to their set-points")
        assert not probe.last("/bha/board_sensors").supply_pressure_low
    finally:
        probe.close()
        assert nodes.stop_node("simulator") == 0, nodes.log("simulator")
