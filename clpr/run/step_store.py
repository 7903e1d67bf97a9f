"""The store of trained steps: one folder per step key (``clpr.engine.step_keys``), its one
reader and writer.

    <root>/<key>/step.pt      the state after the step (a step checkpoint, teacher included)
    <root>/<key>/entry.json   what the key hashes (readable), and the run folder, step and
                              machine that trained it

An entry is written once, as a whole (built under a temporary name and renamed); the first
writer of a key wins and a second finds it there. The store is a cache of work: a run that finds
no entry trains the step and gets the same weights (training is deterministic on one machine),
so deleting the store loses time, never a result.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

from clpr.errors import ClprError
from clpr.io.atomic import staging_dir
from clpr.run import checkpoint as ckpt
from clpr.run.checkpoint import Checkpoint

_KEY = re.compile(r"[0-9a-f]{64}")


class StepStore:
    STEP = "step.pt"
    ENTRY = "entry.json"

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    def __repr__(self) -> str:
        return f"StepStore({str(self.root)!r})"

    def path(self, key: str) -> Path:
        if not _KEY.fullmatch(key):
            raise ClprError(f"{self.root}: '{key}' is not a step key (64 hex digits)")
        return self.root / key

    def has(self, key: str) -> bool:
        folder = self.path(key)
        return (folder / self.STEP).is_file() and (folder / self.ENTRY).is_file()

    def load(self, key: str) -> Checkpoint:
        """The state after the step; a corrupt or partial entry is refused naming its file."""
        return ckpt.read_step(self.path(key) / self.STEP)

    def entry(self, key: str) -> dict:
        """What the key hashes (``inputs``) and who trained it (``trained_by``)."""
        path = self.path(key) / self.ENTRY
        try:
            data = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise ClprError(f"{path}: not a step-store entry ({exc})") from None
        if not isinstance(data, dict) or not {"inputs", "trained_by"} <= data.keys():
            raise ClprError(f"{path}: not a step-store entry (needs 'inputs' and 'trained_by')")
        return data

    @classmethod
    def trainer_of(cls, entry_folder: Path) -> dict:
        """``trained_by`` of the entry in ``entry_folder`` (as a step log names it)."""
        return cls(entry_folder.parent).entry(entry_folder.name)["trained_by"]

    def put(self, key: str, inputs: dict, state: Checkpoint, trained_by: dict) -> bool:
        """Keep a trained step; False when the key was there already (nothing is replaced)."""
        return self._put(key, inputs, trained_by, lambda path: ckpt.write_step(path, state))

    def put_file(self, key: str, inputs: dict, step_file: Path, trained_by: dict) -> bool:
        """Keep a step checkpoint already on disk (a run folder's ``step_N.pt``), linked where
        the file system allows, else copied; checked to be a readable checkpoint first."""
        ckpt.read_step(step_file)

        def write(path: Path) -> None:
            try:
                os.link(step_file, path)
            except OSError:
                shutil.copyfile(step_file, path)

        return self._put(key, inputs, trained_by, write)

    def _put(self, key: str, inputs: dict, trained_by: dict, write) -> bool:
        final = self.path(key)
        if final.exists():
            return False
        try:
            with staging_dir(final) as tmp:
                write(tmp / self.STEP)
                entry = {"key": key, "inputs": inputs, "trained_by": trained_by}
                text = json.dumps(entry, indent=1, sort_keys=True, default=str) + "\n"
                (tmp / self.ENTRY).write_text(text)
        except ClprError:
            if final.exists():  # another run kept the same step meanwhile
                return False
            raise
        return True

    def summary(self) -> list[dict]:
        """One row per entry, oldest trainer step first: the key, the step, what it trained (its
        environments, the method of a later step), the run that trained it and its machine."""
        rows = []
        for key in self.keys():
            entry = self.entry(key)
            inputs, by = entry["inputs"], entry["trained_by"]
            method = (inputs.get("config") or {}).get("method", {}).get("name", "")
            rows.append({"key": key, "step": inputs.get("step"), "train": inputs.get("train"),
                         "method": method or f"place loss ({inputs.get('place_kind')})",
                         "trained_by": by.get("folder"), "cpu": by.get("cpu"),
                         "kernels": by.get("kernels"),
                         "bytes": (self.path(key) / self.STEP).stat().st_size})  # fmt: skip
        return sorted(rows, key=lambda r: (str(r["trained_by"]), r["step"] or 0))

    def keys(self) -> list[str]:
        if not self.root.is_dir():
            return []
        return sorted(p.name for p in self.root.iterdir() if _KEY.fullmatch(p.name))
