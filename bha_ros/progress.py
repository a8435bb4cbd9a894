"""Progress of long work on the terminal, and library warnings as one line of bha's own.

Bars (tqdm) are drawn on stderr only when stderr is a terminal and the command was not
given `--quiet`: in a pipe, a log file or CI they print nothing, so what a script reads
stays what the command prints itself. Warnings that libraries raise during the work
(scipy's, numpy's, ...) are shown as one line `bha <command>: warning: <meaning>` with no
file path: the meaning is the project's own text where the warning is known, else the
library's message.
"""
from __future__ import annotations

import contextlib
import re
import sys
import warnings
from collections.abc import Iterable, Iterator, Mapping
from typing import TextIO, TypeVar

from tqdm import tqdm

T = TypeVar("T")
# Fewest seconds between two redraws of a bar (a fast loop must not spend its time drawing).
_REDRAW_S = 0.2


def shown(quiet: bool = False, stream: TextIO | None = None) -> bool:
    """Whether progress is drawn: not `quiet` and `stream` (default stderr) is a terminal."""
    stream = sys.stderr if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    return not quiet and callable(isatty) and bool(isatty())


def bar(total: float | None, what: str, unit: str = "it", *, quiet: bool = False,
        stream: TextIO | None = None) -> tqdm:
    """A progress bar of `total` units (None: total unknown, the count and rate only), titled
    `what`; unit "s" counts seconds (shown to 0.01 s). Use it as a context manager; where it
    is not shown every call is a no-op."""
    seconds = unit == "s"
    # seconds: no rate ("s/s"), the count to 0.01 s
    layout = None if not seconds else (
        "{l_bar}{bar}| {n_fmt}/{total_fmt} s [{elapsed}<{remaining}]" if total is not None else "{desc}: {n_fmt} s")
    return tqdm(total=total, desc=what, unit=unit, file=sys.stderr if stream is None else stream,
                disable=not shown(quiet, stream), mininterval=_REDRAW_S, dynamic_ncols=True, leave=False,
                unit_scale=seconds, bar_format=layout)


def say(line: str) -> None:
    """Print a line on stderr above any bar that is drawn (a plain print would split it)."""
    tqdm.write(line, file=sys.stderr)


def track(items: Iterable[T], total: int | None, what: str, unit: str = "it", *,
          quiet: bool = False) -> Iterator[T]:
    """`items`, with a bar of `total` of them while they are taken (see `bar`)."""
    with bar(total, what, unit, quiet=quiet) as b:
        for item in items:
            yield item
            b.update(1)


def advance_to(b: tqdm, done: float) -> None:
    """Move the bar `b` to `done` units (for loops that measure progress, e.g. in seconds),
    at most to its total (past it tqdm warns, with its file path)."""
    if b.total is not None:
        done = min(done, b.total)
    if done > b.n:
        b.update(done - b.n)


@contextlib.contextmanager
def plain_warnings(command: str, meanings: Mapping[str, str] | None = None) -> Iterator[None]:
    """Within the block, show each distinct library warning once as one line on stderr:
    `bha <command>: warning: TEXT`. TEXT is the value of the first pattern of `meanings`
    (regular expressions) found in the warning's message, else that message itself."""
    seen: set[str] = set()

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        text = str(message).strip()
        for pattern, meaning in (meanings or {}).items():
            if re.search(pattern, text):
                text = meaning
                break
        else:
            text = " ".join(text.split())  # one line, whatever the library wrote
        if text not in seen:
            seen.add(text)
            tqdm.write(f"bha {command}: warning: {text}", file=sys.stderr)

    # The filters stay as they are (a DeprecationWarning meant for developers stays hidden);
    # only how a shown warning is written changes.
    with warnings.catch_warnings():
        warnings.showwarning = show
        yield
