"""Regenerate README.md's parameter tables from the nodes' PARAMS (run after changing one)."""
import re
import sys
from pathlib import Path

from bha_ros.nodes.param_table import tables

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCK = re.compile(r"(<!-- params:begin -->\n).*?(<!-- params:end -->)", re.S)


def main() -> int:
    text = README.read_text()
    if not BLOCK.search(text):
        print("README.md has no params:begin/end markers", file=sys.stderr)
        return 1
    README.write_text(BLOCK.sub(lambda m: m.group(1) + tables() + m.group(2), text))
    return 0


if __name__ == "__main__":
    sys.exit(main())
