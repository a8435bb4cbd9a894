"""The docs name the namespace the demo's bags are recorded under (it is not /bha)."""
from __future__ import annotations

from pathlib import Path

from bha_ros import demo

ROOT = Path(__file__).resolve().parents[1]


def test_readme_and_bag_docs_name_the_demo_namespace():
    topic = f"/{demo.NAMESPACE}/tip_pose"
    for doc in ("README.md", "docs/bags.md"):
        assert topic in (ROOT / doc).read_text(), f"{doc} does not name the demo's topic {topic}"
