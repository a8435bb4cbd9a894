"""docs/architecture.md stays true: the diagram's topic edges are the nodes' own topics, the
diagram script runs, and every module the page names exists."""
from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

from bha_ros.command.backends import backend_class

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "figure_architecture.py"


def _script():
    spec = importlib.util.spec_from_file_location("figure_architecture", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _topic_edges():
    return sorted({(backend, s, d, label) for backend, edges in _script().GRAPH.items() for s, d, label, kind in edges
                   if kind == "topic"})


def _node_code(node: str) -> str:
    """A node's source plus the bha_ros.nodes modules it imports (its helpers' publishers)."""
    text = (ROOT / "bha_ros" / "nodes" / f"{node}.py").read_text()
    helpers = set(re.findall(r"^from bha_ros\.nodes\.(\w+) import", text, re.M))
    return "\n".join([text] + [(ROOT / "bha_ros" / "nodes" / f"{h}.py").read_text() for h in sorted(helpers)])


def _publishes(node: str, topic: str, backend: str) -> bool:
    """The node's code creates the publisher, or (the gateway) its backend declares the topic."""
    if node == "pressure_command":
        kind = backend_class(backend)
        if topic in (kind.command_topic, kind.readback_topic):
            return True
    return re.search(rf'create_publisher\(\s*\w+,\s*"{re.escape(topic)}"', _node_code(node)) is not None


@pytest.mark.parametrize("backend, source, destination, topic", _topic_edges())
def test_topic_edge_is_in_the_nodes_code(backend, source, destination, topic):
    assert _publishes(source, topic, backend), f"{source} does not publish {topic} (backend {backend})"
    assert re.search(rf'create_subscription\(\s*\w+,\s*"{re.escape(topic)}"', _node_code(destination)), \
        f"{destination} does not subscribe {topic}"


def _viewer_topics():
    return sorted({(s, topic.strip()) for edges in _script().GRAPH.values() for s, d, label, kind in edges
                   if kind == "viewer" for topic in label.replace("\n", " ").split(",")})


@pytest.mark.parametrize("source, topic", _viewer_topics())
def test_viewer_topic_is_published_by_its_node(source, topic):
    assert re.search(rf'create_publisher\(\s*\w+,\s*"{re.escape(topic)}"', _node_code(source)), \
        f"{source} does not publish {topic}"


def test_move_tip_action_is_served_by_the_controller():
    assert any(d == "controller" and "move_tip" in label for s, d, label, kind in _script().GRAPH["sim"])
    assert re.search(r'ActionServer\(\s*self\._node,\s*MoveTip,\s*"move_tip"', _node_code("controller"))


def test_diagram_script_writes_the_figure(tmp_path):
    out = tmp_path / "architecture.png"
    assert _script().main(["--out", str(out)]) == 0
    assert out.stat().st_size > 20_000


def test_every_module_named_in_the_page_exists():
    text = (ROOT / "docs" / "architecture.md").read_text()
    paths = set(re.findall(r"`((?:bha_ros|scripts|test|config)/[\w/.]*)`", text))
    assert len(paths) > 20
    missing = sorted(p for p in paths if not (ROOT / p).exists())
    assert not missing, missing
