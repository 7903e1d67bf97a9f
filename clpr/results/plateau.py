"""Whether each step of a run had levelled off, from a record's learning curve (pure).

For every step, the curve of the environments that step trains (its own): Recall@1 at the
step's last curve point, and the *gain over the last third* of the step, the slope of a
least-squares line through the curve points of that third times its length. The line keeps a
single noisy evaluation from deciding the verdict, as the difference of two points would.
A step has levelled off when that gain is at most ``LEVEL_POINTS`` over at least
``MIN_POINTS`` curve points in its last third; with fewer it is unmeasured, neither levelled
nor rising. A step has also not levelled off when it did not learn: its own environments end at
or below the training-free floor of their data (``clpr.results.floor``), where one is recorded.
A claim resting on a cell with such a step reads "not levelled" (``levelling``).
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass

import numpy as np

LEVEL_POINTS = 1.0  # Recall@1 points over a step's last third
MIN_POINTS = 5  # curve points in the last third that a verdict on a step needs


@dataclass(frozen=True)
class StepTrend:
    step: int
    environments: tuple[str, ...]
    epochs: int  # the step's last curve point
    final: float  # own environments' mean Recall@1 there
    gain: float  # over the step's last third; nan with fewer than MIN_POINTS points there

    def levelled(self) -> bool:
        return math.isfinite(self.gain) and self.gain <= LEVEL_POINTS

    def floor_above(self, floor: dict[str, float] | None) -> float | None:
        """The floor of the step's own environments (their mean) when the step ended at or
        below it; None when it ended above, or no floor covers every one of them."""
        if not floor or any(env not in floor for env in self.environments):
            return None
        level = float(np.mean([floor[env] for env in self.environments]))
        return level if self.final <= level else None


def trends(curve: dict[str, list]) -> list[StepTrend]:
    """``curve``: a record's ``learning_curve`` ({step: [[epoch, environment, R@1], ...]})."""
    out, seen = [], set()
    for step in sorted(curve, key=int):
        rows = curve[step]
        own = sorted({env for _, env, _ in rows if env not in seen})
        seen.update(env for _, env, _ in rows)
        by_epoch: dict[int, list[float]] = {}
        for epoch, env, recall in rows:
            if env in own:
                by_epoch.setdefault(int(epoch), []).append(float(recall))
        if not by_epoch:
            continue
        epochs = max(by_epoch)
        points = sorted((e, float(np.mean(v))) for e, v in by_epoch.items())
        out.append(StepTrend(int(step), tuple(own), epochs, points[-1][1], _gain(points, epochs)))
    return out


def _gain(points: list[tuple[int, float]], epochs: int) -> float:
    start = epochs - epochs / 3
    last = [(e, r) for e, r in points if e >= start]
    if len(last) < MIN_POINTS:
        return math.nan
    slope = np.polyfit([e for e, _ in last], [r for _, r in last], 1)[0]
    return float(slope * (epochs / 3))


def step_one_trends(records: list) -> dict[str, StepTrend]:
    """{step-1 weights' sha256: step 1's trend} from the records that trained their step 1
    and have its curve: a cell that took its step 1 from another is judged on that one."""
    out = {}
    for _, record in records:
        curve = record.produced.get("learning_curve") or {}
        if record.step_one.get("trained_here") and "1" in curve:
            out[record.step_one["sha256"]] = trends({"1": curve["1"]})[0]
    return out


def levelling(
    record, floor: dict[str, float] | None = None, step_one: StepTrend | None = None
) -> tuple[str, str]:
    """(state, detail) of a record: ``no`` when a step measurably rose over its last third or
    ended at or below ``floor`` (its data's, {environment: Recall@1}; detail: which steps, by
    how much), ``unmeasured`` when it has no learning curve or a step has too few points, else
    ``yes``. ``step_one``: the trend of the step 1 it took from another cell (its own curve has
    step 1's last evaluation at most: the curve stays its trainer's)."""
    curve = record.produced.get("learning_curve")
    if not curve:
        return "unmeasured", "no learning curve"
    found = trends(curve)
    if step_one is not None and not record.step_one.get("trained_here"):
        found = [step_one] + [t for t in found if t.step != 1]
    failing = [_failing_text(t, floor) for t in found]
    if any(failing):
        return "no", ", ".join(text for text in failing if text)
    unmeasured = [str(t.step) for t in found if not math.isfinite(t.gain)]
    if unmeasured:
        return "unmeasured", f"step {', '.join(unmeasured)} unmeasured"
    return "yes", ""


def _failing_text(trend: StepTrend, floor: dict[str, float] | None) -> str:
    """'' for a step that levelled off above its floor or is unmeasured, else why not."""
    parts = []
    if math.isfinite(trend.gain) and not trend.levelled():
        parts.append(_gain_text(trend.gain))
    level = trend.floor_above(floor)
    if level is not None:
        parts.append(f"{trend.final:.1f} at or below the floor {level:.1f}")
    return f"step {trend.step} " + ", ".join(parts) if parts else ""


def plateau_table(records: list, floors: dict[str, dict[str, float]] | None = None) -> str:
    """Markdown over the records that have learning curves ('' when none has): per row and
    seed, each step's final own-environment Recall@1 and gain over its last third; a step at
    or below its data's training-free floor (``floors``: by prepared sha256) is marked."""
    rows, steps = [], set()
    for _, record in sorted(records, key=lambda x: (x[1].cell.row, x[1].cell.seed)):
        curve = record.produced.get("learning_curve")
        if curve:
            found = trends(curve)
            rows.append((record, found))
            steps.update(t.step for t in found)
    if not rows:
        return ""
    order = sorted(steps)
    buf = io.StringIO()
    head = " | ".join(f"step {s}" for s in order)
    buf.write(f"| row / seed | {head} | later steps levelled off |\n")
    buf.write("|---|" + "---|" * len(order) + "---|\n")
    for record, found in rows:
        by = {t.step: t for t in found}
        floor = floor_of(record, floors)
        cells = [_cell(by.get(s), floor) for s in order]
        later = [t for t in found if t.step > 1]
        buf.write(f"| {record.cell.row} / {record.cell.seed} | {' | '.join(cells)} | "
                  f"{_verdict(later, floor)} |\n")  # fmt: skip
    buf.write(
        f"\nlearning curves: the step's own environments' Recall@1 (%) at the step's end (epochs) "
        f"and, in brackets, its gain over the step's last third (least-squares line); levelled "
        f"off: a gain of at most {LEVEL_POINTS:g} point over at least {MIN_POINTS} points"
        + (", above the training-free floor (≤ floor: at or below it)"
           if any(floor_of(record, floors) for record, _ in rows) else "")
        + "\n"
    )
    return buf.getvalue()


def floor_of(record, floors: dict[str, dict[str, float]] | None) -> dict[str, float] | None:
    """The training-free floor recorded for the data a record ran on, if any."""
    return (floors or {}).get(record.definition.get("prepared_sha256", ""))


def _cell(trend: StepTrend | None, floor: dict[str, float] | None = None) -> str:
    if trend is None:
        return "–"
    gain = "–" if not math.isfinite(trend.gain) else _gain_text(trend.gain)
    level = trend.floor_above(floor)
    below = f" ≤ floor {level:.1f}" if level is not None else ""
    return f"{trend.final:.1f} ({gain}) @{trend.epochs}{below}"


def _gain_text(gain: float) -> str:
    """One decimal, two where one would round onto the threshold's other side (+1.04 is not
    levelled off, and '+1.0' would read as if it were)."""
    short = f"{gain:+.1f}"
    return short if (float(short) <= LEVEL_POINTS) == (gain <= LEVEL_POINTS) else f"{gain:+.2f}"


def _verdict(later: list[StepTrend], floor: dict[str, float] | None = None) -> str:
    """'–' where no later step has two curve points in its last third (a fused twin, which
    only evaluates its twin's trained steps, has one point per step): no verdict, not 'no'."""
    measured = [t for t in later if math.isfinite(t.gain)]
    if not measured:
        return "–"
    failing = [text for text in (_failing_text(t, floor) for t in measured) if text]
    if failing:
        return "no: " + ", ".join(failing)
    unmeasured = [str(t.step) for t in later if not math.isfinite(t.gain)]
    return f"yes; step {', '.join(unmeasured)} unmeasured" if unmeasured else "yes"
