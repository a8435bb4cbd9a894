"""TerminalLink against the emulator (virtual bus, no DDS): set-points applied and read back
through dropped, late, corrupt and error replies; silence then return; a power cycle restarts
the closed loop; bounded back-off then giving up; the node's side never waits on the bus."""
import threading
import uuid

import pytest

from bha_ros.can.codec import Command
from bha_ros.can.emulator import DEFAULT_EMULATOR_REPLY_ID, Fault, ValveTerminalEmulator
from bha_ros.can.link import Backoff, LinkState, TerminalLink
from bha_ros.can.transport import CanTransport, ValveTerminalClient
from bha_ros.errors import BhaError
from waiting import wait_until

# Per-attempt time-out: long enough that an answered request never times out on a loaded
# machine, short enough that silence is found quickly. Faults are injected, not waited for.
TIMEOUT_S = 0.3
# Longest wait for the link to reach a state: generous, a loaded machine must not fail the test.
WAIT_S = 20.0
SETPOINT = [1000, 500, 200, 0, 1200, 800, 0, 0]
OTHER = [300, 300, 300, 300, 300, 300, 0, 0]


@pytest.fixture
def emulator():
    with ValveTerminalEmulator(f"link-{uuid.uuid4().hex}", time_constant_s=0.0) as emu:
        yield emu


@pytest.fixture
def client(emulator):
    transport = CanTransport("virtual", emulator.channel, reply_id=DEFAULT_EMULATOR_REPLY_ID)
    c = ValveTerminalClient(transport, reply_timeout_s=TIMEOUT_S, start_timeout_s=TIMEOUT_S, retries=2)
    c.start_closed_loop()
    yield c
    c.close()


@pytest.fixture
def link(client):
    lnk = TerminalLink(client, poll_period_s=0.05, status_period_s=0.1,
                       backoff=Backoff(first_s=0.05, max_s=0.2, max_attempts=50)).start()
    yield lnk
    lnk.stop()


def applied(emulator, values):
    return lambda: emulator.setpoints_mbar == values


def test_setpoint_applied_and_read_back(emulator, link):
    link.submit(SETPOINT)
    wait_until(applied(emulator, SETPOINT), WAIT_S, "set-point on the terminal")
    wait_until(lambda: link.take_readback() == SETPOINT, WAIT_S, "read-back of the set-point")
    assert link.status().state is LinkState.RUNNING


@pytest.mark.parametrize("fault, kwargs, counter", [
    (Fault.DROP, {}, "timeouts"),
    (Fault.DELAY, {"delay_s": 2 * TIMEOUT_S}, "timeouts"),
    (Fault.CORRUPT_CHECKSUM, {}, "checksum_errors"),
    (Fault.ERROR_REPLY, {}, "error_replies"),
])
def test_single_faults_are_retried_without_leaving_running(emulator, client, link, fault, kwargs, counter):
    emulator.inject(fault, command=Command.SET_PRESSURE, **kwargs)
    link.submit(SETPOINT)
    wait_until(applied(emulator, SETPOINT), WAIT_S, "set-point applied despite the fault")
    assert getattr(client.counters, counter) >= 1
    assert client.counters.failed_requests == 0
    status = link.status()
    assert status.state is LinkState.RUNNING and status.restarts == 0


def test_persistent_error_replies_probe_then_resend(emulator, client, link):
    # Every attempt of one set request refused: the link probes the status (loop on), runs
    # again and re-sends the set-point, without restarting anything.
    emulator.inject(Fault.ERROR_REPLY, count=3, command=Command.SET_PRESSURE)
    link.submit(SETPOINT)
    wait_until(applied(emulator, SETPOINT), WAIT_S, "set-point re-sent after the probe")
    assert client.counters.failed_requests >= 1
    wait_until(lambda: link.status().state is LinkState.RUNNING, WAIT_S, "running again")
    assert link.status().restarts == 0


def test_silence_then_return(emulator, link):
    link.submit(SETPOINT)
    wait_until(applied(emulator, SETPOINT), WAIT_S, "first set-point")
    emulator.silent = True
    link.submit(OTHER)
    wait_until(lambda: link.status().state is LinkState.NO_REPLY, WAIT_S, "the silence noticed")
    assert "not answering" in link.status().message
    assert emulator.setpoints_mbar == SETPOINT  # nothing got through
    emulator.silent = False
    wait_until(applied(emulator, OTHER), WAIT_S, "the current set-point applied once the terminal answers")
    wait_until(lambda: link.status().state is LinkState.RUNNING, WAIT_S, "running again")
    assert link.status().restarts == 0


def test_power_cycle_restarts_closed_loop_and_hands_back_a_vented_terminal(emulator, link):
    link.submit(SETPOINT)
    wait_until(applied(emulator, SETPOINT), WAIT_S, "first set-point")
    emulator.power_cycle()  # loop off, set-points 0; nothing new is submitted
    wait_until(link.take_restarted, WAIT_S, "the restart flagged to the gateway")
    assert emulator.closed_loop
    assert emulator.setpoints_mbar == [0] * 8
    assert link.status().restarts == 1
    # The old set-point is not re-applied behind the gateway's back; the next one is.
    link.submit(OTHER)
    wait_until(applied(emulator, OTHER), WAIT_S, "the gateway's next set-point applied")


def test_set_refused_because_loop_off_leads_to_restart(emulator, link):
    wait_until(lambda: link.take_readback() is not None, WAIT_S, "link running")
    emulator.power_cycle()
    link.submit(SETPOINT)  # refused with error replies: loop off
    wait_until(link.take_restarted, WAIT_S, "restart")
    assert emulator.closed_loop and link.status().restarts == 1


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_bounded_back_off_then_gives_up_until_rearmed(emulator, client):
    clock = FakeClock()
    lnk = TerminalLink(client, poll_period_s=0.05, backoff=Backoff(first_s=0.1, max_s=0.3, max_attempts=4),
                       clock=clock)  # driven by step(), no thread
    emulator.silent = True
    lnk.step()  # the poll fails after all attempts
    assert lnk.status().state is LinkState.NO_REPLY
    assert lnk.step() > 0  # nothing due before the first back-off
    delays = []
    for _ in range(3):
        clock.t += 1.0
        lnk.step()  # a probe, fails
        delays.append(lnk.status().message.rsplit(" in ", 1)[1])
    assert delays == ["0.1 s", "0.2 s", "0.3 s"]  # doubling, capped
    clock.t += 1.0
    lnk.step()
    status = lnk.status()
    assert status.state is LinkState.FAILED and "gave up after 4 attempts" in status.message
    sent = len(emulator.requests)
    for _ in range(5):
        clock.t += 10.0
        lnk.step()
    assert len(emulator.requests) == sent  # given up: no more traffic
    emulator.silent = False
    lnk.rearm()
    lnk.step()
    assert lnk.status().state is LinkState.RUNNING


def test_the_node_side_never_waits_on_the_bus(client):
    lnk = TerminalLink(client, poll_period_s=0.05).start()
    try:
        # Hold the transport's lock as a request in flight would (a silent bus: seconds).
        with client.transport._lock:
            done = threading.Event()

            def node_side():
                lnk.submit(SETPOINT)
                lnk.take_readback()
                lnk.take_restarted()
                lnk.status()
                lnk.rearm()
                done.set()
            threading.Thread(target=node_side, daemon=True).start()
            assert done.wait(20.0), "a node-side call waited for the bus"
    finally:
        lnk.stop()


def test_backoff_refuses_nonsense():
    with pytest.raises(BhaError):
        Backoff(first_s=0.0)
    with pytest.raises(BhaError):
        Backoff(max_attempts=0)
