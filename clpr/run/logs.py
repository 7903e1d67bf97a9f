"""The per-epoch logs of a run folder, written as training goes and read back for records:

* ``ScalarLog``: one CSV row per epoch (losses, each term's non-zero share, batch size, seconds)
  and TensorBoard events;
* ``CurveLog``: Recall@1 within a step (``eval.curve_every``), one row per environment and point.

Paths come from ``RunFolder``; these types know the rows.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

from clpr.io.epoch_csv import keep_epochs

CURVE_HEADER = ["step", "epoch", "global_epoch", "environment", "recall_at_1"]


class ScalarLog:
    """Per-epoch scalars: a CSV (append-only, one flushed row per epoch) and TensorBoard events
    under ``board`` (``tensorboard --logdir <run>``): losses per global epoch in
    ``train``, Recall@1 per protocol step in ``recall``."""

    def __init__(self, path: Path, board: Path, keep=None, resumed_at=None) -> None:
        """``keep(step, epoch) -> bool``: continue an existing log, keeping only the rows of
        epochs that the resumed checkpoint includes (later ones are trained again).
        ``resumed_at = (global epoch, steps recorded)`` of that checkpoint: TensorBoard drops the
        events written after it (its purge step), so a resumed run shows each epoch once."""
        from torch.utils.tensorboard import SummaryWriter

        self.path = path
        self.header = None if keep is None else keep_epochs(self.path, keep)
        epoch, steps = (None, None) if resumed_at is None else (resumed_at[0], resumed_at[1] + 1)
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
        """A learning-curve point (``CurveLog``) at the epochs trained so far."""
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


def loss_terms_per_step(path: Path) -> dict[str, dict]:
    """Per step: each loss term's mean over the step's epochs, and its non-zero share of the
    batches (the mean of the epochs' shares)."""
    steps: dict[str, dict] = {}
    if not path.is_file():
        return steps
    with path.open(newline="") as handle:
        for row in csv.DictReader(handle):
            entry = steps.setdefault(row["step"], {"epochs": 0, "mean": {}, "nonzero": {}})
            entry["epochs"] += 1
            for kind, column in (("mean", "terms"), ("nonzero", "terms_nonzero")):
                for term, value in json.loads(row.get(column) or "{}").items():
                    entry[kind][term] = entry[kind].get(term, 0.0) + float(value)
    for entry in steps.values():
        for kind in ("mean", "nonzero"):
            entry[kind] = {t: round(v / entry["epochs"], 6) for t, v in entry[kind].items()}
    return steps


def train_seconds_per_step(path: Path) -> dict[str, float]:
    out: dict[str, float] = {}
    if path.is_file():
        with path.open(newline="") as handle:
            for row in csv.DictReader(handle):
                out[row["step"]] = out.get(row["step"], 0.0) + float(row["seconds"])
    return {k: round(v, 2) for k, v in out.items()}


def batch_sizes_per_step(path: Path) -> dict[str, list[int]]:
    """Per step: [first, largest] batch size of its epochs (batch expansion grows it)."""
    sizes: dict[str, list[int]] = {}
    if path.is_file():
        with path.open(newline="") as handle:
            for row in csv.DictReader(handle):
                sizes.setdefault(row["step"], []).append(int(row["batch_size"]))
    return {step: [b[0], max(b)] for step, b in sizes.items()}


def updates_per_step(path: Path) -> dict[str, int]:
    """Per step: the optimizer updates its epochs made (logs written before the ``updates``
    column have none: such a step is left out)."""
    out: dict[str, int] = {}
    if path.is_file():
        with path.open(newline="") as handle:
            for row in csv.DictReader(handle):
                if row.get("updates") not in (None, ""):
                    out[row["step"]] = out.get(row["step"], 0) + int(row["updates"])
    return out


class CurveLog:
    """A run's learning curve (``learning_curve.csv``). ``keep(step, epoch) -> bool``: continue an
    existing file, keeping only the rows of epochs that the resumed checkpoint includes."""

    def __init__(self, path: Path, keep=None) -> None:
        self.path = path
        if keep is not None:
            keep_epochs(self.path, keep)
        elif self.path.is_file():
            self.path.unlink()  # a fresh run in a --force'd folder

    def write(self, step: int, epoch: int, global_epoch: int, recalls: dict[str, float]) -> None:
        """One evaluation: ``step`` and ``epoch`` 1-based (epochs of the step done)."""
        new = not self.path.is_file()
        with self.path.open("a", newline="") as handle:
            writer = csv.DictWriter(handle, CURVE_HEADER)
            if new:
                writer.writeheader()
            for env, value in recalls.items():
                writer.writerow(
                    {
                        "step": step,
                        "epoch": epoch,
                        "global_epoch": global_epoch,
                        "environment": env,
                        "recall_at_1": round(float(value), 4),
                    }
                )


def read_curve(path: Path) -> list[dict]:
    """The rows of a run's learning curve, typed; [] when the run recorded none."""
    if not path.is_file():
        return []
    with path.open(newline="") as handle:
        return [
            {
                "step": int(r["step"]),
                "epoch": int(r["epoch"]),
                "global_epoch": int(r["global_epoch"]),
                "environment": r["environment"],
                "recall_at_1": float(r["recall_at_1"]),
            }
            for r in csv.DictReader(handle)
        ]
