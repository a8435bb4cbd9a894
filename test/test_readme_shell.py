"""The README's shell lines, run the way a new user runs them.

Every line of every ```bash block of README.md is taken from the README itself and typed
into a fresh shell: `env -i` with only HOME (a new, empty one), the system's PATH and this
test's ROS_DOMAIN_ID, then `. scripts/env.sh` as the README says, then the line. Commands
are reached only by the name a user types (`bha`, `python`). Long runners (`bha bringup`,
`bha record`, the own-node example) are stopped as a user stops them: SIGINT to the
shell's process group, as Ctrl-C in a terminal does. Each command must exit 0 and print
its expected line; a README line that no test runs fails the test. The one liberty taken:
outputs under `out/` go to the test's temporary directory instead of the checkout's.
The quick start's `make demo` / `make test` are the CI job itself (.ci/run runs them in a
clean environment); here only their presence in .ci/run is checked.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from bha_msgs.msg import BellowsPressures
from bha_ros.names import BELLOWS_NAMES, END_EFFECTOR_NAMES
from ros_harness import Probe, on_disk_counts
from waiting import wait_until

REPO = Path(__file__).resolve().parents[1]
README = (REPO / "README.md").read_text()
SYSTEM_PATH = "/usr/local/bin:/usr/bin:/bin"
ENV_LINE = ". scripts/env.sh"


def _sections(text: str) -> list[tuple[str, str]]:
    """(level-2 heading, body up to the next level-2 heading); '' for the part before any."""
    parts = re.split(r"^## (.+)$", text, flags=re.M)
    return [("", parts[0])] + list(zip(parts[1::2], parts[2::2]))


def _blocks(body: str, language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```", body, flags=re.S | re.M)


def shell_lines(heading: str) -> list[str]:
    """The command lines of the bash blocks of one README section, comments dropped."""
    bodies = [b for h, b in _sections(README) if h == heading]
    assert bodies, f"README.md has no section '## {heading}'"
    lines = []
    for block in _blocks(bodies[0], "bash"):
        for line in block.splitlines():
            command = re.sub(r"\s+#.*$", "", line).strip()
            if command and not command.startswith("#"):
                lines.append(command)
    return lines


class Shell:
    """One README line typed into a fresh shell (see the module docstring)."""

    def __init__(self, line: str, home: Path, out: Path, domain_id: int, cwd: Path | None = None) -> None:
        self.line = line
        typed = line.replace("out/", f"{out}/")
        script = f"{ENV_LINE}\n" + (f"cd {cwd}\n" if cwd else "") + f"{typed}\n"
        self.log_path = out / f"shell-{time.monotonic_ns()}.log"
        with open(self.log_path, "w") as log:
            self.proc = subprocess.Popen(
                ["/bin/bash", "-c", script], cwd=REPO, stdout=log, stderr=subprocess.STDOUT,
                env={"HOME": str(home), "PATH": SYSTEM_PATH, "ROS_DOMAIN_ID": str(domain_id)},
                start_new_session=True)

    def output(self) -> str:
        return self.log_path.read_text()

    def wait_for(self, pattern: str, timeout_s: float) -> re.Match:
        found: list[re.Match] = []

        def seen() -> bool:
            if self.proc.poll() is not None and not re.search(pattern, self.output(), re.M):
                raise AssertionError(f"`{self.line}` exited ({self.proc.returncode}) before printing "
                                     f"/{pattern}/:\n{self.output()}")
            found[:] = [m for m in [re.search(pattern, self.output(), re.M)] if m]
            return bool(found)

        wait_until(seen, timeout_s, f"`{self.line}` to print /{pattern}/", period_s=0.1)
        return found[0]

    def ctrl_c(self) -> None:
        os.killpg(self.proc.pid, signal.SIGINT)

    def finish(self, expected: str, timeout_s: float = 60.0) -> re.Match:
        """Wait for the exit; status 0 and a line matching `expected`, or fail with the output."""
        try:
            self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.kill()
            raise AssertionError(f"`{self.line}` still running after {timeout_s} s:\n{self.output()}") from None
        out = self.output()
        assert self.proc.returncode == 0, f"`{self.line}` exited {self.proc.returncode}:\n{out}"
        assert "Traceback" not in out, out
        match = re.search(expected, out, re.M)
        assert match, f"`{self.line}` did not print /{expected}/:\n{out}"
        return match

    def kill(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()


class Lines:
    """The README lines of some sections; each test takes the ones it runs, none may be left."""

    def __init__(self, *headings: str) -> None:
        self.left = [line for h in headings for line in shell_lines(h)]

    def take(self, start: str) -> str:
        matching = [line for line in self.left if line.startswith(start)]
        assert matching, f"no README line starting with {start!r} left in {self.left}"
        self.left.remove(matching[0])
        return matching[0]

    def take_env_lines(self) -> None:
        """`. scripts/env.sh` is the first line of every shell here."""
        self.left = [line for line in self.left if line != ENV_LINE]

    def assert_all_taken(self) -> None:
        assert not self.left, f"README shell lines no test runs: {self.left}"


@pytest.fixture
def user(tmp_path, ros_domain_id):
    """A new user's HOME and output folder; `user(line)` opens a shell typing `line`."""
    home, out = tmp_path / "home", tmp_path / "work"
    home.mkdir()
    out.mkdir()
    shells: list[Shell] = []

    def open_shell(line: str, cwd: Path | None = None) -> Shell:
        shells.append(Shell(line, home, out, ros_domain_id, cwd))
        return shells[-1]

    open_shell.out = out
    open_shell.domain_id = ros_domain_id
    yield open_shell
    for shell in shells:
        shell.kill()


# The sections whose bash blocks the tests below run, line by line.
RUN_SECTIONS = ("", "Running the suite", "Bags")
# Sections whose lines another test runs: test_workspace_build.py builds the venv-underlay
# recipe word for word (the ROS-install recipe beside it needs a ROS install and rosdep).
RUN_ELSEWHERE = ("ROS 2 workspace build",)


def test_every_shell_block_is_in_a_section_run_here():
    with_shell = {h for h, body in _sections(README) if _blocks(body, "bash")}
    run = set(RUN_SECTIONS) | set(RUN_ELSEWHERE)
    assert with_shell <= run, f"bash blocks no test runs, in: {with_shell - run}"


def test_quick_start_make_lines_are_the_ci_job():
    lines = shell_lines("")
    make_lines = [line for line in lines if line.startswith("make ")]
    assert make_lines == ["make demo", "make test"], lines
    ci = (REPO / ".ci" / "run").read_text()
    loop = re.search(r"^for target in (.+); do$", ci, re.M)
    assert loop and set(loop.group(1).split()) == {"lint", "demo", "test"}, \
        "`.ci/run` must run both make lines and `make lint`"
    assert "env -i" in ci and SYSTEM_PATH in ci


def test_quick_start_shell(user):
    lines = Lines("")
    lines.left = [line for line in lines.left if not line.startswith("make ")]  # the CI job, see above
    lines.take_env_lines()
    user(lines.take("bha --help")).finish(r"^\s+demo\s+the main job")
    user(lines.take("bha modes")).finish(r"^\s+mode 1:\s+[\d.]+ Hz")
    lines.assert_all_taken()


def _own_node_script() -> tuple[str, str, str]:
    """(file name, command, code) of the README's own-node example, as the README gives them."""
    body = next(b for h, b in _sections(README) if h == "Running the suite")
    own = body[body.index("### Publishing pressures from your own node"):]
    saved = re.search(r"Saved as `([\w.]+)` and started with `(python [\w.]+)`", own)
    assert saved, "README lost the own-node example's file name and command"
    code = _blocks(own, "python")
    assert code, "README lost the own-node example"
    return saved.group(1), saved.group(2), code[0]


def _bellows(msg) -> np.ndarray:
    """The six bellows of a forwarded command (it carries all eight channels by name)."""
    by_name = dict(zip(msg.names, msg.pressures))
    return np.array([by_name[n] for n in BELLOWS_NAMES])


def _forwarded(probe: Probe) -> np.ndarray:
    msg = probe.last("/bha/sim/pressure_command")
    return np.full(6, np.nan) if msg is None else _bellows(msg)


def _accepted(bar: list[float]) -> str:
    """What `bha send` prints for six values in bellows order (every channel, rotation and
    gripper kept), as a regex."""
    channels = [f"{n} {v:g} bar" for n, v in zip(BELLOWS_NAMES, bar)] + [f"{n} kept" for n in END_EFFECTOR_NAMES]
    return re.escape("accepted: " + ", ".join(channels) + " on /bha/pressure_setpoint")


@pytest.mark.ros
def test_running_the_suite_and_recording(user):
    """`bha bringup`, `bha send`, the own-node example and the recording lines, in order."""
    lines = Lines("Running the suite", "Bags")
    lines.take_env_lines()
    held = np.array([1.0, 0, 0, 0, 0.5, 0]) * 1e5

    bringup = user(lines.take("bha bringup"))
    for node in ("simulator", "pressure_command", "controller"):
        bringup.wait_for(rf"\[bha\.{node}\]: ", 120)
    probe = Probe(user.domain_id)  # an observer in the same domain, checking what the commands did
    try:
        probe.subscribe(BellowsPressures, "/bha/sim/pressure_command")

        send = user(lines.take("bha send --bar 1.0 0 0 0 0.5 0 --hold 3"))
        count = int(send.finish("^" + _accepted([1, 0, 0, 0, 0.5, 0]) + r" \((\d+) messages\)$").group(1))
        assert count >= 10  # 3 s at 10 Hz, less the start-up
        assert any(np.allclose(_bellows(m), held) for m in probe.messages("/bha/sim/pressure_command"))
        user(lines.take("bha send --bar 0 0 0 0 0 0")).finish("^" + _accepted([0] * 6) + "$")
        wait_until(lambda: np.allclose(_forwarded(probe), 0.0), 15, "the gateway to vent")

        name, command, code = _own_node_script()
        (user.out / name).write_text(code)
        own = user(command, cwd=user.out)
        own.wait_for(r"\[my_pressures\]: publishing", 60)
        wait_until(lambda: np.allclose(_forwarded(probe), held), 15, "the own node's set-point forwarded")
        probe.clear("/bha/sim/pressure_command")
        time.sleep(1.5)  # an observation window longer than the watchdog's 1 s, not a synchronisation
        window = probe.messages("/bha/sim/pressure_command")
        assert window and all(np.allclose(_bellows(m), held) for m in window), "the set-point did not hold"
        own.ctrl_c()
        own.finish(r"\[my_pressures\]: publishing")
        wait_until(lambda: np.allclose(_forwarded(probe), 0.0), 15, "the watchdog to vent after the own node")

        record = user(lines.take("bha record"))
        record.wait_for(r"recording /bha/arm_state", 60)
        bag = user.out / "run1"
        wait_until(lambda: on_disk_counts(bag).get("/bha/arm_state", 0) > 0, 30, "arm_state on disk")
        record.ctrl_c()
        assert int(record.finish(r"bag closed: (\d+) messages").group(1)) > 0
        user(lines.take("bha bag info")).finish(r"Topic: /bha/arm_state\s+\| Type: bha_msgs/msg/ArmState")
        user(lines.take("bha plot")).finish(r"/run1_plots/summary\.json$")
        rows = user(lines.take("bha bag export")).finish(r"^wrote (\d+) rows of /bha/tip_pose to .*run1_tip\.csv$")
        assert int(rows.group(1)) > 0
    finally:
        probe.close()
    bringup.ctrl_c()
    bringup.finish(r"^bha bringup: stopping")
    assert "did not stop" not in bringup.output()
    lines.assert_all_taken()

