"""Reading a user's YAML file that must be a mapping, with one-line errors naming the file."""

from __future__ import annotations

from pathlib import Path

import yaml

from clpr.errors import ClprError


def read_yaml_mapping(path: Path, kind: str, shape: str = "a mapping") -> dict:
    """``kind``: what the file is ("config file"); ``shape``: what it must be, for the message."""
    if not path.is_file():
        raise ClprError(f"{path}: {kind} not found")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ClprError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise ClprError(f"{path}: a {kind} must be {shape}")
    return data
