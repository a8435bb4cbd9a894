"""Claims the docs make about the repository stay true: the demo's namespace is named, the
full model carries its status label, every repository path and `bha` command the docs cite
exists, and figures quoted from the code or the configs match them (time steps in
`bha simulate --help`, rosdep keys, the nodes bringup starts, what the gateway accepts)."""
from __future__ import annotations

import re
from pathlib import Path

import yaml

from bha_ros import demo
from bha_ros.cli import COMMANDS, build_parser
from bha_ros.command.validate import Rejection, RejectReason, validate_setpoint
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES, END_EFFECTOR_NAMES
from bha_ros.processes import suite_nodes
from bha_ros.suite import SuiteOptions
from bha_ros.units import HARDWARE_MAX_PRESSURE_PA

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
# A repository path as the docs cite it: in backticks or as a Markdown link target.
_PATH = re.compile(r"(?:`|\]\()((?:docs|config|bha_ros|scripts|test|bench|examples|launch|msg_defs)/[\w/.\-]+?)[`)#]")


def test_readme_and_bag_docs_name_the_demo_namespace():
    topic = f"/{demo.NAMESPACE}/tip_pose"
    for doc in ("README.md", "docs/bags.md"):
        assert topic in (ROOT / doc).read_text(), f"{doc} does not name the demo's topic {topic}"


def test_readme_labels_the_full_model():
    text = " ".join((ROOT / "README.md").read_text().split())
    assert "numerically verified, parameters estimated, not yet validated on hardware" in text


def test_every_cited_repository_path_exists():
    missing = []
    for doc in DOCS:
        base = doc.parent
        for path in _PATH.findall(doc.read_text()):
            if not ((ROOT / path).exists() or (base / path).exists()):
                missing.append(f"{doc.relative_to(ROOT)}: {path}")
    assert not missing, missing


def _config_value(path: str, key: str) -> float:
    """The value of the one entry `key` (at any depth) of a config file."""
    found = []

    def walk(node) -> None:
        if isinstance(node, dict):
            for k, v in node.items():
                if k == key:
                    found.append(v["value"] if isinstance(v, dict) else v)
                walk(v)
    walk(yaml.safe_load((ROOT / path).read_text()))
    assert len(found) == 1, f"{path}: {len(found)} entries {key!r}"
    return float(found[0])


def test_simulate_help_quotes_the_configs_time_steps():
    parser = build_parser(["simulate"])
    simulate = next(a for a in parser._subparsers._actions if a.dest == "command").choices["simulate"]
    dt_help = " ".join(next(a for a in simulate._actions if a.dest == "dt").help.split())
    for path, key in (("config/paper.yaml", "dt"), ("config/arm.yaml", "time_step")):
        assert f"{_config_value(path, key) * 1e3:g} ms in {path}" in dt_help, (path, dt_help)


_NUMBERS = {"one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "seven": 7, "eight": 8}


def test_ros_doc_names_every_rosdep_key_the_repository_defines():
    defined = set(yaml.safe_load((ROOT / "rosdep" / "bha_ros.yaml").read_text()))
    text = " ".join((ROOT / "docs" / "ros.md").read_text().split())
    claim = re.search(r"`rosdep/bha_ros.yaml` defines the (\w+) pip keys rosdistro lacks \(([^)]*)\)", text)
    assert claim, "docs/ros.md no longer says which keys rosdep/bha_ros.yaml defines"
    assert _NUMBERS.get(claim.group(1)) == len(defined), (claim.group(1), sorted(defined))
    assert set(re.findall(r"`([\w-]+)`", claim.group(2))) == defined


def test_readme_bringup_line_names_the_nodes_bringup_starts():
    line = next(li for li in (ROOT / "README.md").read_text().splitlines() if li.startswith("bha bringup  "))
    listed = re.sub(r"\([^)]*\)", "", line.split("#", 1)[1].split(" in /bha")[0])
    started = [n.executable for n in suite_nodes(SuiteOptions())]
    assert [name.strip() for name in listed.split(",")] == started


def test_bellows_pressures_comment_says_what_the_gateway_takes():
    """The message's comment lists the set-point forms the gateway's check takes: all six
    bellows by name, the end effector alone, 6 or 8 values without names; a subset of the
    bellows is refused."""
    comment = " ".join((ROOT / "msg_defs/bha_msgs/msg/BellowsPressures.msg").read_text().replace("#", " ").split())
    words = {n: w for w, n in _NUMBERS.items()}
    assert f"`names` lists all {words[len(BELLOWS_NAMES)]} bellows" in comment
    assert f"holds {len(BELLOWS_NAMES)} values (the bellows, in order) or {len(CHANNEL_NAMES)} (full order)" in comment
    assert "`names` lists only " + " and/or ".join(END_EFFECTOR_NAMES) in comment
    assert "Naming some but not all bellows" in comment and "is refused" in comment
    limit = HARDWARE_MAX_PRESSURE_PA
    refused = validate_setpoint(list(BELLOWS_NAMES[:2]), [1e4, 1e4], CHANNEL_NAMES, limit)
    assert isinstance(refused, Rejection) and refused.reason == RejectReason.MISSING_NAME
    for names, count in ((list(BELLOWS_NAMES), 6), (list(END_EFFECTOR_NAMES), 2), ([], 6), ([], 8)):
        assert not isinstance(validate_setpoint(names, [1e4] * count, CHANNEL_NAMES, limit), Rejection)


def test_every_bha_command_the_docs_cite_exists():
    cited = {m for doc in DOCS for m in re.findall(r"`bha ([a-z][a-z-]*)", doc.read_text())}
    assert cited - set(COMMANDS) == set(), sorted(cited - set(COMMANDS))
    # and the ones a doc says are missing are not commands already
    not_yet = (ROOT / "docs" / "identification.md").read_text().split("## Not covered yet", 1)[1]
    assert "Pot calibration:" not in not_yet and "`bha calibrate-pots`" in not_yet
