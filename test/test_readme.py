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


REPO = Path(__file__).resolve().parents[1]
_TEXT = [p for d in ("bha_ros", "bench", "docs", "scripts", "test", "config", "launch", ".ci")
         for p in (REPO / d).rglob("*") if p.is_file() and p.suffix in {".py", ".md", ".yaml", ".sh", ""}
         and "__pycache__" not in p.parts] + [REPO / "README.md", REPO / "Makefile"]


def test_docs_link_only_files_the_repository_holds():
    for md in [p for p in _TEXT if p.suffix == ".md"]:
        for target in re.findall(r"\]\(([^)#\s]+)", md.read_text()):
            if not re.match(r"[a-z]+://", target):
                assert (md.parent / target).exists(), f"{md.relative_to(REPO)} links {target}, not in the repository"


def test_nothing_refers_to_the_reference_notes_outside_the_repository():
    for path in _TEXT:
        text = path.read_text(errors="replace")
        for name in ("physics.md", "../shared", "/work/shared"):
            assert name not in text or path == Path(__file__).resolve(), f"{path.relative_to(REPO)} names {name}"
