"""Output folders of the commands: created on demand, a clear error when that fails."""
from __future__ import annotations

from pathlib import Path

from bha_ros.errors import BhaError


def make_output_dir(path: str | Path, what: str = "--out") -> Path:
    """Create `path` (and its parents) if needed and return it.

    Raises:
        BhaError: it cannot be created; the message names `what` (the option or role).
    """
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BhaError(f"{what} {out}: cannot create the folder ({exc.strerror})") from None
    return out
