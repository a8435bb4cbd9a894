"""The project's base error: a problem to report to the user in one line, no traceback."""
from __future__ import annotations

import difflib
from collections.abc import Iterable


class BhaError(Exception):
    """A user mistake (bad argument, bad file) or an environment problem the user can fix.

    The `bha` command prints ``bha: error: <message>`` and exits with status 2.
    """


def closest_name(name: str, valid: Iterable[str]) -> str | None:
    """The valid name most like a mistyped `name` (difflib's ratio >= 0.6), or None."""
    matches = difflib.get_close_matches(name, list(valid), n=1)
    return matches[0] if matches else None
