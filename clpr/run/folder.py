"""``RunFolder``: the one type that knows what a run folder holds and in which format.

A run folder describes itself: its config and protocol (enough to resume or re-run it), the
versions that made it, a checkpoint per finished step and the one to continue from, the recall
matrix with its summary metrics, per-epoch logs, the machine and evaluation time of each step and
every query's retrieval outcome. Engine, report, sweep, place and the results ledger all read
and write it through this type; the file names below are spelled nowhere else.
"""

from __future__ import annotations

import csv
import io
import json
import os
import platform
import shutil
import subprocess
from pathlib import Path

import numpy as np
import torch
import yaml

import clpr
from clpr.errors import ClprError
from clpr.eval.continual import summary_metrics
from clpr.io.atomic import refuse_existing, write_json, write_text
from clpr.io.lock import FolderLock, refuse_if_locked
from clpr.run import checkpoint as ckpt
from clpr.run import logs, retrieval
from clpr.run.checkpoint import Checkpoint


class RunFolder:
    CONFIG = "config.yaml"
    PROTOCOL = "protocol.yaml"
    VERSIONS = "versions.json"
    CHECKPOINTS = "checkpoints"
    RECALL = "recall_matrix.json"
    RECALL_CSV = "recall_matrix.csv"
    METRICS = "metrics.json"
    SCALARS = "scalars.csv"
    STEP_LOG = "steps.json"
    CURVE = "learning_curve.csv"
    TENSORBOARD = "tensorboard"
    REPORT = "report"
    RETRIEVAL = "retrieval"
    PARENT = "parent.json"  # an extended run: the finished run it continues
    ENTRIES = frozenset(
        (CONFIG, PROTOCOL, VERSIONS, CHECKPOINTS, RECALL, RECALL_CSV, METRICS, SCALARS)
        + (STEP_LOG, CURVE, TENSORBOARD, REPORT, RETRIEVAL, PARENT)
    )

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    def __repr__(self) -> str:
        return f"RunFolder({str(self.path)!r})"

    def __str__(self) -> str:
        return str(self.path)

    # -- life -------------------------------------------------------------------------------
    @classmethod
    def create(cls, path: Path, config: dict, protocol: dict, force: bool) -> "RunFolder":
        """A new run folder with its definition; ``force`` replaces an existing one whole (none
        of its checkpoints may linger)."""
        folder = cls(path)
        refuse_existing(folder.path, force)
        if folder.path.exists():
            shutil.rmtree(folder.path) if folder.path.is_dir() else folder.path.unlink()
        (folder.path / cls.CHECKPOINTS).mkdir(parents=True, exist_ok=True)
        write_text(folder.path / cls.CONFIG, yaml.safe_dump(config, sort_keys=False))
        write_text(folder.path / cls.PROTOCOL, yaml.safe_dump(protocol, sort_keys=False))
        write_json(folder.path / cls.VERSIONS, current_versions())
        return folder

    def lock(self) -> FolderLock:
        """Held while a process trains here: one writer per run folder."""
        return FolderLock(self.path)

    def refuse_if_locked(self) -> None:
        refuse_if_locked(self.path)

    def is_run(self) -> bool:
        """Its definition is there (a run that can be resumed or read)."""
        return (self.path / self.CONFIG).is_file() and (self.path / self.PROTOCOL).is_file()

    def holds_only_run_entries(self) -> bool:
        """Everything in it is what a run writes (a run killed while being created included)."""
        return all(p.name in self.ENTRIES or p.name.startswith(".") for p in self.path.iterdir())

    def is_complete(self, total_steps: int) -> bool:
        """Every step recorded in the recall matrix and checkpointed."""
        if not (self.has_recall() and self.has_step(total_steps)):
            return False
        return len(self.recall()["steps"]) == total_steps

    def require(self, *names: str, what: str = "a finished run folder") -> None:
        for name in names:
            if not (self.path / name).is_file():
                raise ClprError(f"{self.path}: not {what} ({name} missing)")

    # -- definition and versions ------------------------------------------------------------
    def config_data(self) -> dict:
        self.require(self.CONFIG, what="a run folder")
        return _yaml(self.path / self.CONFIG)

    def protocol_data(self) -> dict:
        self.require(self.PROTOCOL, what="a run folder")
        return _yaml(self.path / self.PROTOCOL)

    def definition(self):
        """(RunConfig, Protocol) recorded here."""
        from clpr.config import load_config
        from clpr.protocol import Protocol

        self.require(self.CONFIG, self.PROTOCOL, what="a run folder")
        cfg = load_config(self.path / self.CONFIG)  # keys added since it was made: defaults
        protocol = _validated(Protocol, self.protocol_data(), self.path / self.PROTOCOL)
        return cfg, protocol

    def versions(self) -> dict:
        return _json(self.path / self.VERSIONS)

    # -- the recall matrix and its metrics --------------------------------------------------
    def write_recall(self, matrix, envs, steps, trained=None, recall_at_1pct=None) -> None:
        """recall_matrix.json / .csv (rows = steps, columns = environments, %) and metrics.json.
        mR@1 and forgetting are over the ``trained`` environments (evaluation-only ones such as
        ``unseen`` are generalization, reported apart); default: all."""
        trained = list(envs) if trained is None else list(trained)
        rows = _rows(matrix)
        pct = _rows(recall_at_1pct) if recall_at_1pct is not None else None
        data = {"environments": envs, "trained": trained, "steps": steps, "recall_at_1": rows,
                "recall_at_1pct": pct}  # fmt: skip
        write_json(self.path / self.RECALL, data)
        buf = io.StringIO()
        writer = csv.writer(buf)
        writer.writerow(["step"] + list(envs))
        for name, row in zip(steps, rows):
            writer.writerow([name] + ["" if v is None else v for v in row])
        write_text(self.path / self.RECALL_CSV, buf.getvalue())
        write_json(self.path / self.METRICS, summary_metrics(matrix, envs, trained))

    def has_recall(self) -> bool:
        return (self.path / self.RECALL).is_file()

    def recall(self) -> dict:
        """recall_matrix.json: environments, trained, steps, recall_at_1, recall_at_1pct."""
        return _json(self.path / self.RECALL)

    def metrics(self) -> dict:
        return _json(self.path / self.METRICS)

    # -- checkpoints ------------------------------------------------------------------------
    def step_path(self, step: int) -> Path:
        """The checkpoint after ``step`` (1-based, as in the protocol)."""
        return self.path / self.CHECKPOINTS / f"step_{step}.pt"

    def has_step(self, step: int) -> bool:
        return self.step_path(step).is_file()

    def save_step(self, step: int, checkpoint: Checkpoint) -> Path:
        ckpt.write_step(self.step_path(step), checkpoint)
        return self.step_path(step)

    def load_step(self, step: int) -> Checkpoint:
        return ckpt.read_step(self.step_path(step))

    @property
    def last_path(self) -> Path:
        return self.path / self.CHECKPOINTS / "last.pt"

    def save_last(self, checkpoint: Checkpoint) -> None:
        ckpt.write_last(self.last_path, checkpoint, self.path)

    def load_last(self) -> Checkpoint | None:
        return ckpt.read_last(self.last_path)

    def remove_last(self) -> None:
        self.last_path.unlink(missing_ok=True)

    # -- per-epoch and per-step logs --------------------------------------------------------
    def scalar_log(self, keep=None, resumed_at=None) -> logs.ScalarLog:
        board = self.path / self.TENSORBOARD
        return logs.ScalarLog(self.path / self.SCALARS, board, keep, resumed_at)

    def loss_terms_per_step(self) -> dict[str, dict]:
        return logs.loss_terms_per_step(self.path / self.SCALARS)

    def train_seconds_per_step(self) -> dict[str, float]:
        return logs.train_seconds_per_step(self.path / self.SCALARS)

    def batch_sizes_per_step(self) -> dict[str, list[int]]:
        return logs.batch_sizes_per_step(self.path / self.SCALARS)

    def updates_per_step(self) -> dict[str, int]:
        return logs.updates_per_step(self.path / self.SCALARS)

    def curve_log(self, keep=None) -> logs.CurveLog:
        return logs.CurveLog(self.path / self.CURVE, keep)

    def curve(self) -> list[dict]:
        return logs.read_curve(self.path / self.CURVE)

    def write_step_log(self, step: int, entry: dict) -> None:
        """``steps.json``: per finished step (1-based) its evaluation seconds and the machine it
        ran on (a resumed run may continue on another one); a step trained again replaces its
        entry."""
        log = self.step_log()
        log[step] = entry
        write_json(self.path / self.STEP_LOG, {str(k): v for k, v in sorted(log.items())})

    def step_log(self) -> dict[int, dict]:
        path = self.path / self.STEP_LOG
        if not path.is_file():
            return {}
        try:
            return {int(k): v for k, v in _json(path).items()}
        except (ValueError, AttributeError):
            raise ClprError(f"{path}: not a clpr step log (steps must be numbered)") from None

    # -- an extended run's parent ----------------------------------------------------------
    def adopt_history(self, parent: "RunFolder", steps: int) -> None:
        """The records of the parent's first ``steps`` steps, so that this folder tells its whole
        story (per-epoch logs, step log, learning curve, retrieval records, step checkpoints;
        hard links where the file system allows: the parent's files are never written)."""
        for name in (self.SCALARS, self.STEP_LOG, self.CURVE):
            if (parent.path / name).is_file():
                shutil.copy2(parent.path / name, self.path / name)
        for step in range(1, steps + 1):
            _link_or_copy(parent.step_path(step), self.step_path(step))
            for record in sorted((parent.path / self.RETRIEVAL / f"step_{step}").glob("*.npz")):
                _link_or_copy(record, self.path / record.relative_to(parent.path))

    def write_parent(self, info: dict) -> None:
        write_json(self.path / self.PARENT, info)

    def parent(self) -> dict | None:
        """What an extended run continues (run folder, its steps, its final weights' hash)."""
        path = self.path / self.PARENT
        return _json(path) if path.is_file() else None

    # -- retrieval records ------------------------------------------------------------------
    def write_retrieval(self, record: retrieval.RetrievalRecord) -> Path:
        """``retrieval/step_N/<set>.npz`` of the record's step and evaluation set."""
        meta = record.meta
        path = self.path / self.RETRIEVAL / f"step_{meta['step']}" / f"{meta['set']}.npz"
        return retrieval.write_record(path, record)

    def retrieval_records(self, step: int | None = None) -> dict[str, retrieval.RetrievalRecord]:
        """{evaluation set: record} after ``step`` (default: the last step recorded)."""
        base = self.path / self.RETRIEVAL
        if not base.is_dir():
            return {}
        steps = sorted(int(p.name.split("_")[1]) for p in base.glob("step_*") if p.is_dir())
        if not steps:
            return {}
        chosen = steps[-1] if step is None else step
        files = sorted((base / f"step_{chosen}").glob("*.npz"))
        return {p.stem: retrieval.load_record(p) for p in files}


def current_versions() -> dict:
    """clpr, its git commit (and whether tracked files differed from it), torch, numpy, Python."""
    commit, dirty = _git("rev-parse", "HEAD"), None
    if commit:
        dirty = bool(_git("status", "--porcelain", "--untracked-files=no"))
    return {
        "clpr": clpr.__version__,
        "git_commit": commit or None,
        "git_dirty": dirty,
        "torch": torch.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }


def _git(*args: str) -> str:
    try:
        return subprocess.run(
            ["git", *args], capture_output=True, text=True, cwd=Path(__file__).parent, timeout=5
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""


def _link_or_copy(source: Path, target: Path) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.link(source, target)
    except OSError:  # another file system, or links not allowed
        shutil.copy2(source, target)


def _rows(matrix) -> list:
    return [[None if np.isnan(v) else round(float(v), 4) for v in row] for row in matrix]


def _json(path: Path) -> dict:
    if not path.is_file():
        raise ClprError(f"{path}: not found")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ClprError(f"{path}: not valid JSON ({exc.msg}, line {exc.lineno})") from None


def _yaml(path: Path) -> dict:
    from clpr.io.yamlfile import read_yaml_mapping

    return read_yaml_mapping(path, "run folder file")


def _validated(model, data: dict, path: Path):
    from pydantic import ValidationError

    try:
        return model.model_validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        raise ClprError(f"{path}: key '{where}': {first['msg']}") from None
