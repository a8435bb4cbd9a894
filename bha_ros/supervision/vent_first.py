"""What a supervisor does when the gateway dies on the CAN backend: the terminal is vented
before anything else is stopped. The gateway's independent watchdog vents within its
time-out and exits once the gateway is gone; if it does not report a complete vent, the
supervisor vents with a CAN client of its own (the last resort)."""
from __future__ import annotations

from collections.abc import Callable

from bha_ros.can.bus_options import bus_settings
from bha_ros.can.settings import CanSettings
from bha_ros.suite import SuiteOptions
from bha_ros.supervision.deadman import DEFAULT_TIMEOUT_S, EXIT_CLEAN, EXIT_VENTED

# How long the supervisor waits for the watchdog's report, s: its time-out, then the vent
# (pressures down, at most 2 s on the terminal), with room for a loaded machine.
WATCHDOG_REPORT_S = DEFAULT_TIMEOUT_S + 10.0


def terminal_settings(options: SuiteOptions) -> CanSettings:
    """The CanSettings of the terminal the suite's gateway drives (the failsafe vent talks to
    it with these)."""
    if options.virtual_arm_bus:
        return bus_settings(None, "remote", options.virtual_arm_bus)
    return bus_settings(options.can_config, options.interface, options.channel)


def vent_first(options: SuiteOptions, wait_watchdog: Callable[[float], int | None],
               say: Callable[[str], None]) -> bool:
    """The gateway ended: wait for its watchdog's report (`wait_watchdog(timeout_s)` -> its exit
    status, None if still running); vent from here unless it vented or the gateway stopped
    cleanly. True if nothing is left inflated by this suite."""
    code = wait_watchdog(WATCHDOG_REPORT_S)
    if code == EXIT_VENTED:
        say("the gateway's watchdog vented the terminal")
        return True
    if code == EXIT_CLEAN:
        # The gateway said goodbye: it stopped cleanly (vented), or it never drove the arm
        # (e.g. it found another gateway of this arm): a vent from here could hit another suite's.
        say("the gateway stopped cleanly (its watchdog heard its goodbye): nothing to vent")
        return True
    say(f"the gateway's watchdog did not report a complete vent "
        f"({'still running' if code is None else f'status {code}'}): venting from here")
    from bha_ros.can.failsafe import failsafe_vent

    settings = terminal_settings(options)
    say(f"failsafe vent of the terminal on {settings.interface}:{settings.channel}")
    report = failsafe_vent(settings)
    say(f"failsafe vent {'done' if report.ok else 'INCOMPLETE'}: {report.describe()}")
    return report.ok
