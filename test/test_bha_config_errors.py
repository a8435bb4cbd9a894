"""A config file that is not UTF-8, not YAML or missing: one line from every model command,
run as the installed `bha` a user types."""
from __future__ import annotations

import subprocess

import pytest

from bha_ros.processes import find_executable

COMMANDS = (["modes"], ["static"], ["simulate", "--duration", "0.01", "--out", "{tmp}/sim"],
            ["workspace", "--out", "{tmp}/ws"])


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: c[0])
@pytest.mark.parametrize("content,message", [
    ("model: paper\n# Balg für Sektion 1\n".encode("latin-1"),
     "not UTF-8 text (byte 0xfc on line 2); save it as UTF-8"),
    (b"model: [paper\n", "invalid YAML at line 2, column 1"),
    (None, "no such file"),
])
def test_bad_config_file_is_one_line(command, content, message, tmp_path):
    config = tmp_path / "arm.yaml"
    if content is not None:
        config.write_bytes(content)
    argv = [a.format(tmp=tmp_path) for a in command]
    result = subprocess.run([str(find_executable("bha")), *argv, "--config", str(config)],
                            capture_output=True, text=True, timeout=120)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1, result.stderr
    assert lines[0].startswith(f"bha: error: {config}: {message}"), lines[0]
