"""Write requirements.txt from the venv: every installed wheel, pinned.

`pip freeze` is not usable as it is: the ROS 2 wheels carry the egg-info of the ROS Python
packages they contain (action_msgs, rclpy, ...), which pip lists as distributions although
no index has them. Only distributions installed from a wheel (dist-info) are written.
"""
import importlib.metadata as md
import sys
from pathlib import Path

HEADER = """# Pinned environment: ROS 2 Kilted wheels, build tools for bha_msgs, runtime and test libraries.
# Regenerate after a change with: .venv/bin/python scripts/freeze_requirements.py
"""
SKIP = {"pip", "setuptools", "bha-ros"}


def main() -> int:
    pins = {}
    for dist in md.distributions():
        name = dist.metadata["Name"]
        key = name.lower().replace("_", "-")
        # _path: where the metadata lives (public only on PathDistribution, what distributions() yields).
        if str(getattr(dist, "_path", "")).endswith(".egg-info") or key in SKIP:
            continue
        direct_url = dist.read_text("direct_url.json")
        if direct_url and "editable" in direct_url:
            continue
        pins[key] = f"{name}=={dist.version}"
    out = Path(__file__).resolve().parents[1] / "requirements.txt"
    out.write_text(HEADER + "\n".join(pins[k] for k in sorted(pins)) + "\n")
    print(f"{out}: {len(pins)} pins", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
