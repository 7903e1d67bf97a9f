"""Learning curves: Recall@1 of a run's environments within a step, every few epochs.

A step's recall row says where a step ended; whether it had stopped learning (a plateau) or was
still climbing, and when an old environment was lost, needs the recall during the step
(``eval.curve_every``). The engine evaluates after every N epochs of a step with the same
``evaluate`` the step's end uses, and the step's own end evaluation is the curve's last point of
the step (so the last epoch is not evaluated twice). Rows go to ``learning_curve.csv``
(step, epoch, global_epoch, environment, recall_at_1), appended and flushed one evaluation at a
time; a resumed run keeps the rows of the epochs its checkpoint includes, like ``scalars.csv``.
"""

from __future__ import annotations

import csv
from pathlib import Path

from clpr.io.epoch_csv import keep_epochs

CURVE_FILE = "learning_curve.csv"
HEADER = ["step", "epoch", "global_epoch", "environment", "recall_at_1"]


def curve_environments(protocol, t: int, which: str) -> list[str]:
    """The environments a curve point of step ``t`` evaluates: those trained in steps <= t
    (``seen``) or in step t (``current``), in the order the step evaluates them."""
    trained = {e for s in protocol.steps[: t + 1] for e in s.train}
    own = set(protocol.steps[t].train)
    chosen = trained if which == "seen" else own
    return [e for e in protocol.steps[t].evaluate if e in chosen]


def due(every: int, epoch: int, epochs: int) -> bool:
    """A curve point after ``epoch`` (0-based) of a step of ``epochs``: every ``every`` epochs,
    not after the last (the step's end evaluation is that point)."""
    return every > 0 and (epoch + 1) % every == 0 and epoch + 1 < epochs


class CurveLog:
    """``learning_curve.csv`` of a run folder. ``keep(step, epoch) -> bool``: continue an
    existing file, keeping only the rows of epochs that the resumed checkpoint includes."""

    def __init__(self, run_dir: Path, keep=None) -> None:
        self.path = run_dir / CURVE_FILE
        if keep is not None:
            keep_epochs(self.path, keep)
        elif self.path.is_file():
            self.path.unlink()  # a fresh run in a --force'd folder

    def write(self, step: int, epoch: int, global_epoch: int, recalls: dict[str, float]) -> None:
        """One evaluation: ``step`` and ``epoch`` 1-based (epochs of the step done)."""
        new = not self.path.is_file()
        with self.path.open("a", newline="") as handle:
            writer = csv.DictWriter(handle, HEADER)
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


def read_curve(run_dir: Path) -> list[dict]:
    """The rows of a run's learning curve, typed; [] when the run recorded none."""
    path = Path(run_dir) / CURVE_FILE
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
