"""Moved to bha_ros.share (kept until every caller imports from there)."""
from bha_ros.share import DEFAULT_CONFIG, model_config_path, share_config

__all__ = ["DEFAULT_CONFIG", "model_config_path", "share_config"]
