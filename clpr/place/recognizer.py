"""``PlaceRecognizer``: a trained run's model as a place-recognition service.

It describes clouds exactly as the run's evaluation did: the method's own ``describe`` with the
final model and, for a fusing method (KDF), the frozen previous model, so a database built here
reproduces the run's recall (tested).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import torch

from clpr.config import resolve_device
from clpr.errors import ClprError
from clpr.methods.base import build_method
from clpr.models.build import build_backbone
from clpr.models.describe import describe_in_batches, on_device
from clpr.models.precision import resolve_precision, set_precision
from clpr.place.database import Match, PlaceDatabase
from clpr.place.scans import load_scan
from clpr.run.checkpoint import weights_sha256


class PlaceRecognizer:
    def __init__(self, method, model, teacher=None, device="cpu", meta: dict | None = None):
        self.method, self.model, self.teacher = method, model.eval(), teacher
        if teacher is not None:
            teacher.eval()
        self.device = torch.device(device)
        self.meta = dict(meta or {})
        self.database: PlaceDatabase | None = None

    @classmethod
    def from_run(cls, run_dir: str | Path, step: int | None = None, device: str = "auto"):
        """The model after ``step`` (default: the last) of a finished run folder."""
        from clpr.run import RunFolder

        folder = RunFolder(run_dir)
        cfg, protocol = folder.definition()
        steps = len(protocol.steps)
        step = steps if step is None else step
        if not 1 <= step <= steps:
            raise ClprError(f"{folder}: step must be in 1..{steps}, got {step}")
        if not folder.has_step(step):
            raise ClprError(
                f"{folder.step_path(step)}: not found (is the run finished up to step {step}?)"
            )
        state = folder.load_step(step)
        dev = resolve_device(device)
        model = build_backbone(cfg.backbone.name, **cfg.backbone.params)
        model.load_state_dict(state.model)
        teacher = None
        if state.teacher is not None:
            teacher = build_backbone(cfg.backbone.name, **cfg.backbone.params)
            teacher.load_state_dict(state.teacher)
            teacher = teacher.to(dev).requires_grad_(False)
        precision = resolve_precision(cfg.precision, dev)  # as the run's own evaluation
        for described in (model, teacher):
            if described is not None:
                set_precision(described, precision)
        method = build_method(cfg.method.name, cfg.method.params)
        meta = {
            "run": str(folder.path.resolve()),
            "step": step,
            "method": cfg.method.name,
            "backbone": cfg.backbone.name,
            "weights_sha256": described_by(state),
        }
        return cls(method, model.to(dev), teacher, dev, meta)

    def describe(self, scans, batch: int = 32, progress=None) -> np.ndarray:
        """Scans -> (N, D) descriptors. ``scans``: (N, P, 3) model-input clouds, one (P, 3)
        cloud, or scan files (.bin / .npy / .pcd, see ``clpr.place.scans``; read a batch at a
        time). ``progress(n)``: after each batch of n scans."""
        describe = on_device(lambda x: self.method.describe(self.model, self.teacher, x),
                             self.device)  # fmt: skip
        out = describe_in_batches(describe, _as_clouds(scans), batch, progress)
        if out.size:
            self.meta["descriptor_dim"] = int(out.shape[1])
        return out

    def build_database(
        self, scans, positions=None, names=None, search: str = "exact"
    ) -> PlaceDatabase:
        """Describe the scans of visited places and keep them as this recognizer's database
        (``search``: ``exact`` or ``hnsw``, see ``clpr.place.database``)."""
        if names is None and _are_files(scans):
            names = [str(p) for p in scans]
        descriptors = self.describe(scans)
        self.database = PlaceDatabase(descriptors, positions, names, self.meta, search)
        return self.database

    def use_database(self, database: PlaceDatabase) -> None:
        """Query a saved database; refused when another model described it: another run or
        step, the same run folder trained again since (other weights), or descriptors of
        another width."""
        mine = (self.meta.get("run"), self.meta.get("step"))
        theirs = (database.meta.get("run"), database.meta.get("step"))
        if theirs != mine and theirs != (None, None):
            raise ClprError(
                f"the database was built with {theirs[0]} step {theirs[1]}; this recognizer is "
                f"{mine[0]} step {mine[1]} (their descriptors are not comparable)"
            )
        built, now = database.meta.get("weights_sha256"), self.meta.get("weights_sha256")
        if built and now and built != now:
            raise ClprError(
                f"the database was built with other weights of {theirs[0]} step {theirs[1]} "
                f"(trained again since?): build it again with clpr index"
            )
        width = database.meta.get("descriptor_dim")
        if width is not None and self.meta.get("descriptor_dim") not in (None, width):
            raise ClprError(
                f"the database holds {width}-d descriptors, this recognizer makes "
                f"{self.meta['descriptor_dim']}-d ones"
            )
        self.database = database

    def query(self, scan, k: int = 1) -> list[Match]:
        """The k nearest database places to one scan (a cloud or a file), nearest first."""
        if self.database is None:
            raise ClprError("no database: call build_database or use_database first")
        return self.database.matches(self.describe(scan)[0], k)


def described_by(state) -> str:
    """One hash of the weights that make a step's descriptors (model, and teacher for fusion)."""
    parts = [weights_sha256(state.model)]
    if state.teacher is not None:
        parts.append(weights_sha256(state.teacher))
    return hashlib.sha256(":".join(parts).encode()).hexdigest()


def _are_files(scans) -> bool:
    return isinstance(scans, (list, tuple)) and bool(scans) and isinstance(scans[0], (str, Path))


class ScanFiles:
    """Scan files as model-input clouds, read a slice at a time."""

    def __init__(self, paths) -> None:
        self.paths = list(paths)

    def __len__(self) -> int:
        return len(self.paths)

    def __getitem__(self, rows: slice) -> np.ndarray:
        return np.stack([load_scan(p) for p in self.paths[rows]])


def _as_clouds(scans):
    if isinstance(scans, (str, Path)):
        scans = [scans]
    if _are_files(scans):
        return ScanFiles(scans)
    clouds = np.asarray(scans, dtype=np.float32)
    if clouds.ndim == 2:
        clouds = clouds[None]
    if clouds.ndim != 3 or clouds.shape[2] != 3:
        raise ClprError(f"describe takes (N, num_points, 3) clouds, got {clouds.shape}")
    return clouds
