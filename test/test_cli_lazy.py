"""`bha` loads only the chosen command's group: `bha --help` imports none, and a missing
optional package (python-can) breaks only the commands that need it."""
from __future__ import annotations

import argparse
import importlib
import json
import subprocess
import sys
from pathlib import Path

from bha_ros.cli import COMMANDS, build_parser
from bha_ros.processes import find_executable

ROOT = Path(__file__).resolve().parents[1]


def _registered(module_name: str) -> dict[str, str]:
    """The commands a group module registers, with their help."""
    sub = argparse.ArgumentParser().add_subparsers()
    importlib.import_module(module_name).register(sub)
    return {a.dest: a.help for a in sub._choices_actions}


def test_command_table_is_what_the_groups_register():
    by_module: dict[str, dict[str, str]] = {}
    for name, (module, text) in COMMANDS.items():
        by_module.setdefault(module, {})[name] = text
    for module, commands in by_module.items():
        assert _registered(module) == commands, module
    everything = next(a for a in build_parser()._actions if a.dest == "command")
    assert set(everything.choices) == set(COMMANDS)


def test_help_imports_no_command_group():
    script = ("import sys, json\nfrom bha_ros.cli import main\n"
              "try:\n    main(['--help'])\nexcept SystemExit as e:\n    code = e.code\n"
              "mods = sorted(m for m in sys.modules if m.split('.')[0] in ('numpy', 'rclpy', 'can', 'mcap') "
              "or m.startswith(('bha_ros.model', 'bha_ros.can', 'bha_ros.bag', 'bha_ros.demo', "
              "'bha_ros.subcommands')))\n"
              "print(json.dumps([code, mods]), file=sys.stderr)")
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    code, imported = json.loads(result.stderr.strip().splitlines()[-1])
    assert code == 0 and imported == []
    for name in COMMANDS:
        assert f"    {name} " in result.stdout or f"    {name}\n" in result.stdout, name


def test_without_python_can_only_the_can_commands_fail(tmp_path):
    # A `can` module that behaves as if python-can were not installed, found first.
    (tmp_path / "can.py").write_text("raise ModuleNotFoundError(\"No module named 'can'\", name='can')\n")
    env = {**__import__("os").environ, "PYTHONPATH": str(tmp_path)}
    bha = str(find_executable("bha"))

    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([bha, *args], capture_output=True, text=True, timeout=120, env=env, cwd=ROOT)

    helped = run("--help")
    assert helped.returncode == 0 and "can" in helped.stdout and "modes" in helped.stdout, helped.stderr
    modes = run("modes", "--config", "config/paper.yaml", "--count", "1", "--json")
    assert modes.returncode == 0, modes.stderr
    assert len(json.loads(modes.stdout)["frequencies_hz"]) == 1
    monitor = run("can", "monitor", "--interface", "virtual", "--channel", "x")
    assert monitor.returncode == 2
    assert monitor.stderr.strip() == ("bha: error: `bha can` needs the Python package 'can', which is not installed "
                                      "(`make setup` installs every dependency)")
