"""README stays true: its parameter tables are the nodes' own, its commands exist."""
import re
from pathlib import Path

from bha_ros.cli import build_parser
from bha_ros.nodes.param_table import tables

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def test_parameter_tables_match_the_nodes():
    block = re.search(r"<!-- params:begin -->\n(.*?)<!-- params:end -->", README, re.S)
    assert block, "README.md lost its params markers"
    assert block.group(1) == tables(), "run: python scripts/update_readme_params.py"


def test_readme_leads_with_the_two_commands():
    first_block = README.split("```")[1]
    assert "make demo" in first_block and "make test" in first_block


def test_every_bha_command_in_the_readme_exists():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    used = set(re.findall(r"`bha ([a-z]+)", README))
    assert used, "no bha commands found in README"
    assert used <= set(sub.choices), used - set(sub.choices)
