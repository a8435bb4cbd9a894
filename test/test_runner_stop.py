"""The nodes' stop handler (bha_ros.nodes.runner._Stop), in this process: a signal during the
build ends it at once; while spinning a signal only asks for the stop, and a callback still
busy CALLBACK_GRACE_S later is cut off (a numba compile in the simulator's first step held
a stop for the whole compile); on_stop and close are never cut."""
from __future__ import annotations

import os
import signal
import time

import pytest

from bha_ros.nodes.runner import CALLBACK_GRACE_S, _Stop, _StopRequested


@pytest.fixture
def stop():
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield _Stop("test")
    finally:
        for s, handler in saved.items():
            signal.signal(s, handler)


def _busy(seconds: float) -> float:
    """Python work for `seconds` (as a long callback or a compile); returns how long it ran."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        sum(range(1000))
    return time.monotonic() - t0


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_the_build_ends_it_at_once(stop, signum):
    def factory():
        os.kill(os.getpid(), signum)
        _busy(5.0)  # a model build, a numba cache load
        raise AssertionError("the build went on after the signal")

    t0 = time.monotonic()
    with pytest.raises(_StopRequested):
        stop.building(factory)
    assert time.monotonic() - t0 < 0.5 and stop.requested


def test_while_spinning_a_signal_asks_and_a_callback_that_overruns_is_cut_off(stop):
    stop.building(lambda: None)
    os.kill(os.getpid(), signal.SIGTERM)
    assert stop.requested                       # the loop ends at its next poll ...
    t0 = time.monotonic()
    with pytest.raises(_StopRequested):
        _busy(5.0)                              # ... unless a callback holds it up
    assert CALLBACK_GRACE_S <= time.monotonic() - t0 < CALLBACK_GRACE_S + 0.5


def test_on_stop_and_close_are_not_cut(stop):
    stop.building(lambda: None)
    os.kill(os.getpid(), signal.SIGINT)
    stop.stopping()
    assert _busy(CALLBACK_GRACE_S + 0.3) >= CALLBACK_GRACE_S + 0.3   # no _StopRequested
    os.kill(os.getpid(), signal.SIGINT)          # a second signal while closing is only noted
    assert _busy(0.1) >= 0.1 and stop.requested
