"""The cells of a sweep, their state on disk, and the run of one cell (in this process or a
worker process)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from clpr.config import ComponentConfig, RunConfig, load_config
from clpr.methods.base import build_method
from clpr.sweep.spec import BackboneEntry, MethodEntry, SweepSpec


@dataclass
class Cell:
    method: MethodEntry
    backbone: BackboneEntry
    seed: int
    folder: Path
    config: RunConfig
    leader: Optional["Cell"] = None  # the cell whose step 1 this one starts from

    @property
    def name(self) -> str:
        return f"{self.backbone.name}/{self.method.slug()}/seed{self.seed}"


def build_cells(spec: SweepSpec, out: Path) -> list[Cell]:
    """Leaders (cells that train their step 1) come before the cells that share it."""
    base = load_config(spec.config_path(), [f"protocol={spec.protocol}", *spec.overrides])
    cells, leaders = [], {}
    for backbone in spec.backbones:
        for seed in spec.seeds:
            for method in spec.methods:
                cfg = base.model_copy(deep=True)
                cfg.seed = seed
                cfg.backbone = ComponentConfig(name=backbone.name, params=backbone.params)
                cfg.method = ComponentConfig(name=method.name, params=method.params)
                if spec.prepared:
                    cfg.prepared = spec.prepared
                folder = out / backbone.name / method.slug() / f"seed{seed}"
                cell = Cell(method, backbone, seed, folder, cfg)
                kind = build_method(method.name, method.params).place_kind
                key = (backbone.name, repr(sorted(backbone.params.items())), seed, kind)
                if spec.share_initial and key in leaders:
                    cell.leader = leaders[key]
                    cell.config.initial_from = str(cell.leader.folder)
                else:
                    leaders[key] = cell
                cells.append(cell)
    return sorted(cells, key=lambda c: c.leader is not None)


def state(cell: Cell, total_steps: int) -> str:
    """``done`` (every step recorded and checkpointed), ``partial`` or ``todo``."""
    matrix = cell.folder / "recall_matrix.json"
    if not cell.folder.exists():
        return "todo"
    if matrix.is_file() and (cell.folder / "checkpoints" / f"step_{total_steps}.pt").is_file():
        if len(json.loads(matrix.read_text())["steps"]) == total_steps:
            return "done"
    return "partial"


def run_cell(config: dict, protocol: str, prepared: str, folder: str, threads: int, progress: bool):
    """One cell, from plain data (picklable for a worker process). A partial folder of an
    interrupted cell is this sweep's own output: it is replaced."""
    import torch

    from clpr.engine.train import run_protocol
    from clpr.protocol import load_protocol

    if threads > 0:
        torch.set_num_threads(threads)
    cfg = RunConfig.model_validate(config)
    run_protocol(
        cfg, load_protocol(protocol), Path(prepared), Path(folder), force=True, progress=progress
    )
    return folder
