"""bha_ros.progress: bars only on a terminal and without --quiet; library warnings as one
line of bha's own (`bha workspace` with a Sobol count that is not a power of two)."""
from __future__ import annotations

import contextlib
import fcntl
import io
import os
import pty
import struct
import subprocess
import sys
import termios
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TextIO

import pytest

from bha_ros import progress

ROOT = Path(__file__).resolve().parents[1]


@contextlib.contextmanager
def _terminal() -> Iterator[tuple[TextIO, Callable[[], str]]]:
    """A stream on a pseudo-terminal (the way a user's shell is seen) and a function that
    returns what was drawn on it so far."""
    master, slave = pty.openpty()
    # a new pty is 0 x 0, where tqdm draws nothing: give it a terminal's size
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    os.set_blocking(master, False)

    def drawn() -> str:
        try:
            return os.read(master, 65536).decode(errors="replace")
        except BlockingIOError:
            return ""
    try:
        with os.fdopen(os.dup(slave), "w") as terminal:
            assert terminal.isatty()
            yield terminal, drawn
    finally:
        os.close(master)
        os.close(slave)


def _drawn_on_pty(quiet: bool) -> str:
    """What a 5-step bar draws on a pseudo-terminal."""
    with _terminal() as (terminal, drawn):
        with progress.bar(5, "solving", "solve", quiet=quiet, stream=terminal) as b:
            for _ in range(5):
                b.update(1)
        terminal.flush()
        return drawn()


def test_bar_is_drawn_on_a_terminal():
    drawn = _drawn_on_pty(quiet=False)
    assert "solving" in drawn and "/5 " in drawn and "solve/s" in drawn


def test_quiet_draws_nothing_on_a_terminal():
    assert _drawn_on_pty(quiet=True) == ""


def test_nothing_is_drawn_when_not_a_terminal():
    stream = io.StringIO()
    assert not progress.shown(stream=stream)
    with progress.bar(5, "solving", stream=stream) as b:
        b.update(5)
    assert stream.getvalue() == ""


def test_advance_to_stops_at_the_total(capsys):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # tqdm warns (TqdmWarning) past the total
        with _terminal() as (terminal, _), progress.bar(1.0, "held", "s", stream=terminal) as b:
            progress.advance_to(b, 0.5)
            progress.advance_to(b, 1.25)
            assert b.n == 1.0


def test_track_yields_every_item_whether_shown_or_not():
    assert list(progress.track(range(4), 4, "x", quiet=True)) == [0, 1, 2, 3]


def test_library_warning_becomes_one_line_of_ours(capsys):
    with progress.plain_warnings("demo", {r"require n to be": "fewer points than ideal"}):
        for _ in range(3):
            warnings.warn("The balance properties of Sobol' points require n to be a power of 2.", UserWarning,
                          stacklevel=1)
        warnings.warn("something\nelse", RuntimeWarning, stacklevel=1)
    err = capsys.readouterr().err.splitlines()
    assert err == ["bha demo: warning: fewer points than ideal", "bha demo: warning: something else"]


@pytest.mark.parametrize("samples, warned", [(67, True), (68, False)])
def test_workspace_says_in_one_line_what_an_uneven_sobol_count_means(tmp_path, samples, warned):
    """67 samples = the 64 corners and 3 Sobol points (not a power of two); 68: 4 (one)."""
    proc = subprocess.run([sys.executable, "-m", "bha_ros", "workspace", "--config", "config/arm.yaml",
                           "--samples", str(samples), "--out", str(tmp_path)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Warning" not in proc.stderr and "site-packages" not in proc.stderr, proc.stderr
    ours = [line for line in proc.stderr.splitlines() if line.startswith("bha workspace: warning:")]
    if warned:
        assert len(ours) == 1 and "3 Sobol samples" in ours[0] and "--samples 64 + 2^k (e.g. 68)" in ours[0]
        assert proc.stderr.strip().splitlines() == ours  # and nothing else: no bar in a pipe
    else:
        assert proc.stderr.strip() == ""
