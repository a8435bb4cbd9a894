"""A node's watch on the process that supervises it (`bha bringup`, `ros2 launch`).

The nodes run in sessions of their own (a Ctrl-C in the terminal reaches only the
supervisor, which stops them in order), so a supervisor that dies without stopping them
(SIGKILL, a closed terminal's SIGHUP) would leave them running unwatched. The supervisor
names itself in the environment it gives its children; each node stops once it is gone.
"""
from __future__ import annotations

import os
from pathlib import Path

from bha_ros.errors import BhaError

ENV_VAR = "BHA_SUPERVISOR_PID"


def supervisor_environment(pid: int | None = None) -> dict[str, str]:
    """The environment entry naming `pid` (default: this process) as the supervisor."""
    return {ENV_VAR: str(os.getpid() if pid is None else pid)}


class SupervisorWatch:
    """Is the supervisor `pid` still there? (Its parent or not: a zombie counts as gone.)"""

    def __init__(self, pid: int) -> None:
        self.pid = pid
        self._is_parent = os.getppid() == pid
        if not self.alive():
            raise BhaError(f"{ENV_VAR}={pid}: no such process (the supervisor is gone before the start)")

    @classmethod
    def from_environment(cls) -> SupervisorWatch | None:
        text = os.environ.get(ENV_VAR, "")
        if not text:
            return None
        try:
            pid = int(text)
        except ValueError:
            raise BhaError(f"{ENV_VAR}={text!r}: not a process id") from None
        if pid <= 1:
            raise BhaError(f"{ENV_VAR}={pid}: not a supervisor's process id")
        return cls(pid)

    def alive(self) -> bool:
        if self._is_parent:
            return os.getppid() == self.pid  # re-parented once the supervisor is gone
        return process_alive(self.pid)

    def describe(self) -> str:
        return f"the supervisor (pid {self.pid})"


def process_alive(pid: int) -> bool:
    """The process exists and is not a zombie (exited, not yet reaped by its parent)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[-1].split()[0] != "Z"

