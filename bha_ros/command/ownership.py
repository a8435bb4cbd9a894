"""Who owns the arm: the one set-point source whose set-points the gateway forwards.

Set-points name their source (bha_msgs/BellowsPressures `source`: "controller", "bha_send",
a user's name; empty = `ANONYMOUS`). Rules, with time passed in (the gateway's steady clock):

- Nobody owns the arm: the first valid set-point's source takes it.
- The owner's set-points are accepted; every other source's are refused (`NOT_OWNER`)
  unless its set-point asks to `take_over`: then that source owns the arm from this
  set-point on and the former owner is refused from its next set-point (it is pre-empted).
- The owner lapses when it has had no accepted set-point for ``lapse_s`` (the gateway's
  watchdog time, after which the watchdog has vented anyway): the arm is free again.
- `release` frees the arm at once (the gateway disabled or deactivated).

Take-over is a flag on the set-point, not a service: the command that takes the arm is the
first one forwarded for its new owner (no window where the arm belongs to a source that has
sent nothing), and any publisher can do it without a service client.
"""
from __future__ import annotations

from dataclasses import dataclass

from bha_ros.command.validate import Rejection, RejectReason
from bha_ros.errors import BhaError

ANONYMOUS = "anonymous"  # the name of the source of set-points whose `source` is empty
CONTROLLER = "controller"  # the source name the controller node sends with


def source_name(source: str) -> str:
    """The name a set-point's `source` field stands for (empty: `ANONYMOUS`)."""
    return source.strip() or ANONYMOUS


@dataclass(frozen=True)
class Change:
    """An ownership change worth a log line: ``owner`` is the new owner (None: free),
    ``preempted`` the owner it was taken from (None: the arm was free, or is freed)."""

    owner: str | None
    text: str
    preempted: str | None = None


class Ownership:
    """The arm's owner; see the module docstring.

    Args:
        lapse_s: an owner silent (no accepted set-point) this long loses the arm, s (> 0).
    """

    def __init__(self, lapse_s: float) -> None:
        self.lapse_s = lapse_s
        self.owner: str | None = None
        self._last_s = 0.0
        self._changes: list[Change] = []

    @property
    def lapse_s(self) -> float:
        return self._lapse_s

    @lapse_s.setter
    def lapse_s(self, value: float) -> None:
        if not value > 0:
            raise BhaError(f"ownership lapse = {value} s: must be > 0")
        self._lapse_s = float(value)

    def claim(self, source: str, take_over: bool, now_s: float) -> Rejection | None:
        """A valid set-point from ``source`` (a `source_name`) at ``now_s``: None if it may
        be forwarded (its source owns the arm now), else why not."""
        self.expire(now_s)
        if self.owner is None:
            self._change(source, f"{source} owns the arm")
        elif self.owner != source:
            if not take_over:
                return Rejection(RejectReason.NOT_OWNER, (
                    f"arm owned by {self.owner} (its last set-point {now_s - self._last_s:.2f} s ago): send with "
                    f"take_over to take it, or wait until {self.owner} is silent for {self.lapse_s:g} s"))
            self._change(source, f"{source} took the arm over from {self.owner}", preempted=self.owner)
        self._last_s = now_s
        return None

    def expire(self, now_s: float) -> None:
        """Free the arm if its owner has been silent for ``lapse_s``."""
        if self.owner is not None and now_s - self._last_s >= self.lapse_s:
            self._change(None, f"{self.owner} silent for {self.lapse_s:g} s: the arm is free")

    def release(self, why: str) -> None:
        """Free the arm now (``why``: for the log line)."""
        if self.owner is not None:
            self._change(None, f"{self.owner} no longer owns the arm: {why}")

    def take_changes(self) -> list[Change]:
        """The changes since the last call, oldest first."""
        changes, self._changes = self._changes, []
        return changes

    def _change(self, owner: str | None, text: str, preempted: str | None = None) -> None:
        self.owner = owner
        self._changes.append(Change(owner, text, preempted))


class YieldToOwner:
    """The controller's side of ownership: it pauses when the gateway says another source owns
    the arm, and resumes only when enabled again, then taking the arm back (`take_over`) until
    the gateway accepts it. It does not resume by itself when the other owner goes silent: the
    arm was vented by the watchdog then, and must not start to move on its own.

    Args:
        source: this sender's source name.
    """

    def __init__(self, source: str = CONTROLLER) -> None:
        self.source = source
        self.paused_by: str | None = None
        self.take_over = False
        self._since_stamp_s = -float("inf")

    def on_status(self, source: str, stamp_s: float, accepted: bool, reason: str, owner: str) -> str | None:
        """A `setpoint_status` verdict; returns a line for the log when this pauses the sender.
        Verdicts on set-points stamped before the last `enable` are ignored (in flight)."""
        if source != self.source or stamp_s < self._since_stamp_s:
            return None
        if accepted:
            self.take_over = False
            return None
        if reason != RejectReason.NOT_OWNER.value or self.paused_by is not None:
            return None
        self.paused_by = owner or "another source"
        self.take_over = False
        return (f"paused: {self.paused_by} took the arm over; enable the controller again to take it back "
                f"(bha enable on --node {self.source})")

    def enable(self, stamp_s: float) -> None:
        """Enabled (again) at ``stamp_s`` (the sender's stamp clock): resume and take the arm back."""
        self.paused_by = None
        self.take_over = True
        self._since_stamp_s = stamp_s
