"""The checkpoint: one schema (``Checkpoint``), one writer and one reader per kind of file.

* ``last.pt`` (``write_last`` / ``read_last``): the state to continue from, rewritten atomically
  (temp file + fsync + rename) behind a header with a SHA-256 of its payload, so a truncated or
  corrupted file is refused, never loaded as valid.
* ``step_N.pt`` (``write_step`` / ``read_step``): the state after step N, a plain torch file
  (``torch.load(..., weights_only=True)`` reads it outside clpr too).

Both hold the same payload: the fields of ``Checkpoint`` plus ``format`` and ``version``.
Files of version 1 (written before the schema had a name) load through ``_from_version_1``;
a version this clpr does not know is refused in one line.
"""

from __future__ import annotations

import hashlib
import io
from dataclasses import MISSING, dataclass, fields
from pathlib import Path
from typing import Optional

import torch

from clpr.errors import ClprError
from clpr.io.atomic import atomic_write

FORMAT = "clpr.checkpoint"
VERSION = 2
MAGIC = b"CLPR-CHECKPOINT-1 "


@dataclass
class Checkpoint:
    """A run's whole state between two epochs.

    ``next_step`` steps are finished (0-based index of the step to continue with); ``epoch``
    epochs of that step are done (0: at its start). ``teacher`` is the frozen previous model of
    the step the weights come from (inside a step, or the step a step file closes); ``optimizer``,
    ``scheduler`` and ``batch_size`` only inside a step. ``recall`` / ``recall_at_1pct``: the
    (steps, environments) matrices so far, NaN where not evaluated."""

    next_step: int
    epoch: int
    backbone: dict  # {"name": ..., "params": {...}}
    place_kind: str  # the place loss step 1 was trained with: "triplet" or "contrastive"
    model: dict
    method: dict
    memory: dict
    rng: dict
    recall: list
    recall_at_1pct: list
    global_epoch: int
    teacher: Optional[dict] = None
    optimizer: Optional[dict] = None
    scheduler: Optional[dict] = None
    batch_size: Optional[int] = None

    @property
    def mid_step(self) -> bool:
        return self.epoch > 0

    @property
    def backbone_name(self) -> str:
        return self.backbone.get("name")

    def payload(self) -> dict:
        """What the file holds (shallow: tensors are not copied)."""
        own = {f.name: getattr(self, f.name) for f in fields(self)}
        return {"format": FORMAT, "version": VERSION, **own}

    @classmethod
    def from_payload(cls, payload, path: Path) -> "Checkpoint":
        if not isinstance(payload, dict):
            raise ClprError(f"{path}: not a clpr checkpoint (no mapping inside)")
        if payload.get("format") == 1:  # version 1 named itself by a bare number
            payload = _from_version_1(payload)
        elif payload.get("format") != FORMAT:
            raise ClprError(f"{path}: not a clpr checkpoint (format {payload.get('format')!r})")
        elif payload.get("version") != VERSION:
            raise ClprError(
                f"{path}: checkpoint version {payload.get('version')!r}; this clpr reads versions "
                f"1 to {VERSION} (a newer clpr wrote it: upgrade clpr to read it)"
            )
        names = [f.name for f in fields(cls)]
        for name in (f.name for f in fields(cls) if f.default is MISSING):
            if name not in payload:
                raise ClprError(f"{path}: checkpoint has no '{name}' (damaged or not clpr's)")
        return cls(**{k: payload.get(k) for k in names})


def _from_version_1(old: dict) -> dict:
    """A version-1 payload in this version's names: the backbone was a bare name in ``last.pt``,
    the full matrices were ``recall_all`` / ``recall_pct_all``, the place loss defaulted."""
    backbone = old.get("backbone") or {"name": old.get("backbone_name"), "params": None}
    renamed = {"recall": old.get("recall_all"), "recall_at_1pct": old.get("recall_pct_all")}
    kept = {k: v for k, v in old.items() if k not in ("recall", "recall_at_1pct")}
    place_kind = old.get("place_kind", "triplet")
    return {**kept, **renamed, "backbone": backbone, "place_kind": place_kind}


def safe_load(source, path: Path):
    """``torch.load`` with ``weights_only=True``: tensors, numbers, strings and plain containers
    only, so a shared run folder cannot run code (a pickled ``__reduce__`` payload is refused,
    never executed). Every file clpr writes is of that kind."""
    try:
        return torch.load(source, map_location="cpu", weights_only=True)
    except Exception as exc:  # UnpicklingError for foreign objects, others for damaged files
        reason = str(exc).strip().splitlines()[0][:160] if str(exc).strip() else type(exc).__name__
        raise ClprError(
            f"{path}: refused to load: not a plain clpr checkpoint (tensors and plain "
            f"containers only; clpr never runs code from a checkpoint): {reason}"
        ) from None


def framed(payload: bytes) -> bytes:
    """``last.pt``'s bytes: the header with the payload's SHA-256, then the payload."""
    return MAGIC + hashlib.sha256(payload).hexdigest().encode("ascii") + b"\n" + payload


def write_last(path: Path, checkpoint: Checkpoint, run_dir: Path) -> None:
    buf = io.BytesIO()
    torch.save(checkpoint.payload(), buf)
    kept = (
        "training stopped, the last good checkpoint is kept: free space, then "
        f"clpr train --resume {run_dir}"
    )
    with atomic_write(path, "wb", kept) as handle:
        handle.write(framed(buf.getvalue()))


def read_last(path: Path) -> Checkpoint | None:
    if not path.is_file():
        return None
    raw = path.read_bytes()
    head, _, payload = raw.partition(b"\n")
    if not head.startswith(MAGIC) or len(head) != len(MAGIC) + 64:
        raise ClprError(f"{path}: not a clpr checkpoint (bad header)")
    if hashlib.sha256(payload).hexdigest().encode("ascii") != head[len(MAGIC) :]:
        raise ClprError(f"{path}: checksum mismatch (truncated or corrupted checkpoint)")
    return Checkpoint.from_payload(safe_load(io.BytesIO(payload), path), path)


def write_step(path: Path, checkpoint: Checkpoint) -> None:
    with atomic_write(path, "wb") as handle:
        torch.save(checkpoint.payload(), handle)


def read_step(path: Path) -> Checkpoint:
    if not path.is_file():
        raise ClprError(f"{path}: not found")
    return Checkpoint.from_payload(safe_load(path, path), path)


def weights_sha256(model_state: dict) -> str:
    """A hash of a model's weights (names, shapes, dtypes and bytes, in name order)."""
    digest = hashlib.sha256()
    for name in sorted(model_state):
        tensor = model_state[name].detach().cpu().contiguous()
        digest.update(f"{name}:{tuple(tensor.shape)}:{tensor.dtype}".encode())
        digest.update(tensor.reshape(-1).view(torch.uint8).numpy().tobytes())
    return digest.hexdigest()
