"""Claims the docs make about the repository stay true: the demo's namespace is named, the
full model carries its status label, and every repository path the docs cite exists."""
from __future__ import annotations

import re
from pathlib import Path

from bha_ros import demo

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
