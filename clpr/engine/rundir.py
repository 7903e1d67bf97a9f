"""A self-describing run folder: config, protocol, versions, checkpoints, recall matrix."""

from __future__ import annotations

import csv
import io
import json
import platform
import shutil
import subprocess
from pathlib import Path

import numpy as np
import torch
import yaml

import clpr
from clpr.errors import ClprError
from clpr.eval.continual import (
    forgetting,
    forgetting_per_env,
    mean_final_recall,
    mean_incremental_recall,
)
from clpr.io.atomic import atomic_write, refuse_existing, write_json, write_text
from clpr.io.epoch_csv import keep_epochs


def create(run_dir: Path, config: dict, protocol: dict, force: bool) -> None:
    refuse_existing(run_dir, force)
    if run_dir.exists():  # --force: the old run goes, none of its checkpoints may linger
        shutil.rmtree(run_dir) if run_dir.is_dir() else run_dir.unlink()
    (run_dir / "checkpoints").mkdir(parents=True, exist_ok=True)
    write_text(run_dir / "config.yaml", yaml.safe_dump(config, sort_keys=False))
    write_text(run_dir / "protocol.yaml", yaml.safe_dump(protocol, sort_keys=False))
    write_json(run_dir / "versions.json", versions())


def load_definition(run_dir: Path):
    """(RunConfig, Protocol) recorded in a run folder."""
    from clpr.config import load_config
    from clpr.protocol import Protocol

    for name in ("config.yaml", "protocol.yaml"):
        if not (run_dir / name).is_file():
            raise ClprError(f"{run_dir}: not a run folder ({name} missing)")
    cfg = load_config(run_dir / "config.yaml")
    protocol = Protocol.model_validate(yaml.safe_load((run_dir / "protocol.yaml").read_text()))
    return cfg, protocol


def versions() -> dict:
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


STEP_LOG = "steps.json"


def write_step_log(run_dir: Path, step: int, entry: dict) -> None:
    """``steps.json``: per finished step (1-based) its evaluation seconds and the machine it
    ran on (a resumed run may continue on another one); a step trained again replaces its
    entry."""
    log = read_step_log(run_dir)
    log[step] = entry
    write_json(run_dir / STEP_LOG, {str(k): v for k, v in sorted(log.items())})


def read_step_log(run_dir: Path) -> dict[int, dict]:
    path = Path(run_dir) / STEP_LOG
    if not path.is_file():
        return {}
    try:
        return {int(k): v for k, v in json.loads(path.read_text()).items()}
    except (json.JSONDecodeError, ValueError, AttributeError):
        raise ClprError(f"{path}: not a clpr step log (invalid JSON)") from None


def step_checkpoint(run_dir: Path, step: int) -> Path:
    """Where a run folder keeps the model after ``step`` (1-based, as in the protocol)."""
    return Path(run_dir) / "checkpoints" / f"step_{step}.pt"


def save_checkpoint(run_dir: Path, step: int, state: dict) -> Path:
    path = step_checkpoint(run_dir, step + 1)
    with atomic_write(path, "wb") as handle:
        torch.save(state, handle)
    return path


def _rows(matrix: np.ndarray) -> list:
    return [[None if np.isnan(v) else round(float(v), 4) for v in row] for row in matrix]


def write_recall(
    run_dir: Path,
    matrix: np.ndarray,
    envs: list[str],
    steps: list[str],
    trained: list[str] | None = None,
    recall_at_1pct: np.ndarray | None = None,
) -> None:
    """recall_matrix.json / .csv (rows = steps, columns = environments, %) and metrics.json.
    mR@1 and forgetting are over the ``trained`` environments (evaluation-only ones such as
    ``unseen`` are generalization, reported apart); default: all."""
    trained = list(envs) if trained is None else list(trained)
    rows = _rows(matrix)
    pct = _rows(recall_at_1pct) if recall_at_1pct is not None else None
    write_json(
        run_dir / "recall_matrix.json",
        {
            "environments": envs,
            "trained": trained,
            "steps": steps,
            "recall_at_1": rows,
            "recall_at_1pct": pct,
        },
    )
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(["step"] + envs)
    for name, row in zip(steps, rows):
        writer.writerow([name] + ["" if v is None else v for v in row])
    write_text(run_dir / "recall_matrix.csv", buf.getvalue())
    write_json(run_dir / "metrics.json", summary_metrics(matrix, envs, trained))


def summary_metrics(matrix: np.ndarray, envs: list[str], trained: list[str]) -> dict:
    cols = [envs.index(e) for e in trained]
    sub = np.asarray(matrix, float)[:, cols]
    per_env = forgetting_per_env(sub)
    final = np.asarray(matrix, float)[-1]
    return {
        "mean_recall_at_1": mean_final_recall(sub),
        "forgetting": forgetting(sub),
        "forgetting_legacy": forgetting(sub, legacy=True),
        "mean_incremental_recall_at_1": mean_incremental_recall(sub),
        "forgetting_per_env": {
            e: (None if np.isnan(f) else float(f)) for e, f in zip(trained, per_env)
        },
        "final_recall_at_1": {e: (None if np.isnan(v) else float(v)) for e, v in zip(envs, final)},
    }


class ScalarLog:
    """Per-epoch scalars: a CSV (append-only, one flushed row per epoch) and TensorBoard events
    under ``<run>/tensorboard`` (``tensorboard --logdir <run>``): losses per global epoch in
    ``train``, Recall@1 per protocol step in ``recall``."""

    def __init__(self, run_dir: Path, keep=None, resumed_at: tuple[int, int] | None = None) -> None:
        """``keep(step, epoch) -> bool``: continue an existing log, keeping only the rows of
        epochs that the resumed checkpoint includes (later ones are trained again).
        ``resumed_at = (global epoch, steps recorded)`` of that checkpoint: TensorBoard drops the
        events written after it (its purge step), so a resumed run shows each epoch once."""
        from torch.utils.tensorboard import SummaryWriter

        self.path = run_dir / "scalars.csv"
        self.header = None if keep is None else keep_epochs(self.path, keep)
        epoch, steps = (None, None) if resumed_at is None else (resumed_at[0], resumed_at[1] + 1)
        board = run_dir / "tensorboard"
        self.writer = SummaryWriter(log_dir=str(board / "train"), purge_step=epoch)
        self.recall_writer = SummaryWriter(log_dir=str(board / "recall"), purge_step=steps)

    def write(
        self,
        row: dict,
        terms: dict[str, float],
        global_step: int,
        fired: dict[str, float] | None = None,
    ) -> None:
        """``terms``: each loss term's mean over the epoch's batches; ``fired``: the share of
        the batches on which it was non-zero (a term that never fires is a bug until shown
        otherwise)."""
        fired = fired or {}
        row = {**row, "terms": json.dumps(terms), "terms_nonzero": json.dumps(fired)}
        if self.header is None:
            self.header = list(row)
            with self.path.open("w", newline="") as handle:
                csv.writer(handle).writerow(self.header)
        with self.path.open("a", newline="") as handle:
            csv.writer(handle).writerow([row.get(k, "") for k in self.header])
        prefix = f"step_{row['step']}"
        for name, value in terms.items():
            self.writer.add_scalar(f"{prefix}/loss_{name}", value, global_step)
        for name, value in fired.items():
            self.writer.add_scalar(f"{prefix}/nonzero_{name}", value, global_step)
        for name in ("non_zero_share", "batch_size", "lr"):
            self.writer.add_scalar(f"{prefix}/{name}", float(row[name]), global_step)
        self.writer.flush()

    def curve(self, recalls: dict[str, float], global_epoch: int) -> None:
        """A learning-curve point (``clpr.engine.curve``) at the epochs trained so far."""
        for env, value in recalls.items():
            self.writer.add_scalar(f"curve/recall_at_1/{env}", value, global_epoch)
        self.writer.flush()

    def recall(self, step: int, recalls: dict[str, float]) -> None:
        for env, value in recalls.items():
            self.recall_writer.add_scalar(f"recall_at_1/{env}", value, step)
        self.recall_writer.flush()

    def close(self) -> None:
        self.writer.close()
        self.recall_writer.close()


RETRIEVAL_FORMAT = "clpr.retrieval"
RETRIEVAL_VERSION = 1


def retrieval_meta(env: str, eval_set, root: Path, recall: float, step: int) -> dict:
    """What a retrieval record says about itself (the file's meta, ``clpr eval``'s records)."""
    return {
        "format": RETRIEVAL_FORMAT,
        "version": RETRIEVAL_VERSION,
        "env": env,
        "set": eval_set.env,
        "style": eval_set.style,
        "step": step,
        "root": str(root),
        "test_m": eval_set.thresholds.test_m,
        "recall_at_1": recall,
        "runs": [r.name for r in eval_set.runs],
    }


def write_outcomes(run_dir: Path, step: int, env: str, eval_set, outcomes, root: Path, recall):
    """``retrieval/step_N/<set>.npz``: every query's top-1 outcome of one evaluation set after
    (1-based) ``step``, with the runs' positions and scan paths — what the retrieval maps draw
    (a few hundred KB for the benchmark, ints and floats only)."""
    meta = retrieval_meta(env, eval_set, root, recall, step)
    arrays = {"meta": np.array(json.dumps(meta)), **outcomes.arrays()}
    for k, run in enumerate(eval_set.runs):
        arrays[f"positions_{k}"] = np.asarray(run.positions, np.float64)
        arrays[f"rel_paths_{k}"] = np.array(run.rel_paths)
    path = run_dir / "retrieval" / f"step_{step}" / f"{eval_set.env}.npz"
    with atomic_write(path, "wb") as handle:
        np.savez_compressed(handle, **arrays)
    return path
