"""``clpr prepare synth ROOT``: the embedded benchmark, whose environments describe themselves."""

from __future__ import annotations

from pathlib import Path

from clpr.data.layout import LAYOUT_FILE, read_layout
from clpr.data.prepare import PreparedEnvironment, PrepareRequest, prepare_environment
from clpr.errors import ClprError
from clpr.registry import register


def _found(root: Path, envs: list[str] | None) -> list[str]:
    root = Path(root)
    if not root.is_dir():
        raise ClprError(f"{root}: dataset root not found")
    found = sorted(p.parent.name for p in root.glob(f"*/{LAYOUT_FILE}"))
    if not found:
        raise ClprError(f"{root}: no environment with a {LAYOUT_FILE} (run clpr synth first)")
    for env in envs or []:
        if env not in found:
            raise ClprError(f"unknown environment '{env}' in {root}; valid: {', '.join(found)}")
    return list(envs) if envs else found


def prepare_synth(root: Path, envs: list[str] | None = None) -> dict[str, PreparedEnvironment]:
    return {
        env: prepare_environment(Path(root), read_layout(Path(root) / env))
        for env in _found(root, envs)
    }


@register("datasets", "synth")
class SynthDataset:
    """Read in place: ``<root>/<env>/layout.json`` names runs, folders and thresholds."""

    def environments(self, req: PrepareRequest) -> list[str]:
        return _found(req.root, req.envs)

    def prepare(self, req: PrepareRequest, scans_dir: Path) -> dict[str, PreparedEnvironment]:
        return prepare_synth(req.root, req.envs)
