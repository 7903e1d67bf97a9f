"""``clpr prepare synth ROOT``: the embedded benchmark, whose environments describe themselves."""

from __future__ import annotations

from pathlib import Path

from clpr.data.layout import LAYOUT_FILE, read_layout
from clpr.data.prepare import prepare_environment
from clpr.errors import ClprError
from clpr.registry import register


@register("datasets", "synth")
def prepare_synth(root: Path, envs: list[str] | None = None) -> dict:
    root = Path(root)
    if not root.is_dir():
        raise ClprError(f"{root}: dataset root not found")
    found = sorted(p.parent.name for p in root.glob(f"*/{LAYOUT_FILE}"))
    if not found:
        raise ClprError(f"{root}: no environment with a {LAYOUT_FILE} (run clpr synth first)")
    for env in envs or []:
        if env not in found:
            raise ClprError(f"unknown environment '{env}' in {root}; valid: {', '.join(found)}")
    return {env: prepare_environment(root, read_layout(root / env)) for env in (envs or found)}
