"""Build an arm model from a config file: the `model:` key selects the implementation."""
from __future__ import annotations

from pathlib import Path

from bha_ros.config_file import Section
from bha_ros.model.interface import ArmModel

MODEL_KINDS = ("paper", "full")


def build_model(config_path: str | Path, **overrides) -> ArmModel:
    """Read `config_path` and build the model it names.

    Keyword overrides are passed to the implementation's `from_config` (e.g. the CLI's
    element count); each implementation documents the ones it accepts.

    Raises:
        ConfigError: the file or one of its values is not valid.
    """
    root = Section.from_file(config_path)
    kind = root.string("model", allowed=MODEL_KINDS)
    if kind == "paper":
        from bha_ros.model.paper_config import from_config as paper_from_config
        return paper_from_config(root, **overrides)
    from bha_ros.model.full import from_config as full_from_config
    return full_from_config(root, **overrides)
