"""The gateway's verdicts on set-points, thinned for the `setpoint_status` topic.

Every set-point gets a verdict (accepted, or refused with a reason), but a 50 Hz controller
must not get 50 status messages a second. Per source, a verdict is published

- at once when it differs from the last one published for that source (accepted, reason or
  owner changed), after the source's pending one (below), so none is skipped;
- otherwise at most every ``period_s``: the newest is kept pending and published when the
  period is over (`due`).

So a sender reads the verdict of its set-point stamped t from the first status of its
source stamped t or later (statuses carry the judged set-point's stamp), at most
``period_s`` after it was judged.
"""
from __future__ import annotations

from dataclasses import dataclass

DEFAULT_STATUS_PERIOD_S = 0.25
_FORGET_AFTER_S = 60.0  # a source silent this long is forgotten (its next verdict goes out at once)


@dataclass(frozen=True)
class Verdict:
    """One set-point's verdict. ``stamp_ns``: the set-point's stamp, ns (ROS time, exact); ``reason``:
    the `RejectReason` value ("" when accepted); ``owner``: the arm's owner after it ("": none)."""

    source: str
    stamp_ns: int
    accepted: bool
    reason: str
    message: str
    owner: str

    @property
    def kind(self) -> tuple[bool, str, str]:
        """What a change of is published at once (the message may differ, e.g. an age)."""
        return self.accepted, self.reason, self.owner


@dataclass
class _Source:
    last: Verdict
    at_s: float
    pending: Verdict | None = None


class VerdictThrottle:
    """See the module docstring; time ``now_s`` is the gateway's steady clock, s."""

    def __init__(self, period_s: float = DEFAULT_STATUS_PERIOD_S) -> None:
        self.period_s = float(period_s)
        self._sources: dict[str, _Source] = {}

    def add(self, verdict: Verdict, now_s: float) -> list[Verdict]:
        """A new verdict; returns those to publish now, oldest first."""
        state = self._sources.get(verdict.source)
        if state is None:
            self._sources[verdict.source] = _Source(verdict, now_s)
            return [verdict]
        if verdict.kind != state.last.kind:
            out = [state.pending] if state.pending is not None else []
            out.append(verdict)
            state.last, state.at_s, state.pending = verdict, now_s, None
            return out
        if now_s - state.at_s >= self.period_s:
            state.last, state.at_s, state.pending = verdict, now_s, None
            return [verdict]
        state.pending = verdict
        return []

    def due(self, now_s: float) -> list[Verdict]:
        """Pending verdicts whose period is over, to publish now."""
        out = []
        for name, state in list(self._sources.items()):
            if state.pending is not None and now_s - state.at_s >= self.period_s:
                out.append(state.pending)
                state.last, state.at_s, state.pending = state.pending, now_s, None
            elif state.pending is None and now_s - state.at_s > _FORGET_AFTER_S:
                del self._sources[name]
        return out


class SenderWatch:
    """A sender's view of the verdicts on its own set-points (`bha send`).

    Feed it every set-point sent (`sent`) and every status heard (`heard`); `refusal` is the
    first refusal of one of its set-points, `confirmed` says whether the newest one was judged
    (the first status of this source stamped at or after it).
    """

    def __init__(self, source: str) -> None:
        self.source = source
        self.first_ns: int | None = None
        self.last_ns: int | None = None
        self.refusal: Verdict | None = None
        self._newest_judged_ns = -1

    def sent(self, stamp_ns: int) -> None:
        if self.first_ns is None:
            self.first_ns = stamp_ns
        self.last_ns = stamp_ns

    def heard(self, verdict: Verdict) -> None:
        if verdict.source != self.source or self.first_ns is None or verdict.stamp_ns < self.first_ns:
            return  # another source's, or on set-points from before this sender started
        self._newest_judged_ns = max(self._newest_judged_ns, verdict.stamp_ns)
        if not verdict.accepted and self.refusal is None:
            self.refusal = verdict

    @property
    def confirmed(self) -> bool:
        return self.last_ns is not None and self._newest_judged_ns >= self.last_ns
