"""Learning curves: Recall@1 of a run's environments within a step, every few epochs.

A step's recall row says where a step ended; whether it had stopped learning (a plateau) or was
still climbing, and when an old environment was lost, needs the recall during the step
(``eval.curve_every``). The engine evaluates after every N epochs of a step with the same
``evaluate`` the step's end uses, and the step's own end evaluation is the curve's last point of
the step (so the last epoch is not evaluated twice). Rows go to the run folder's
learning curve (``clpr.run.logs.CurveLog``), appended and flushed one evaluation at a time; a
resumed run keeps the rows of the epochs its checkpoint includes, as the per-epoch log does.
"""

from __future__ import annotations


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
