"""The one question the loop asks before each step: is it trained already, and where?

In this order: the finished run of ``steps_from`` (every step; it trained what this run would),
``initial_from``'s step 1 (a run at its start), and the store of trained steps (any step entered
at its start, by key: ``clpr.engine.step_keys``). A step found nowhere is trained, then kept in
the store. A taken step is evaluated with this run's method, but a step 1 taken alone (a shared
step 1, not a twin's every step) keeps the recall row it was evaluated with: no teacher yet, so
no evaluation-only parameter acts, and its curve and cost stay its trainer's.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from clpr import machine
from clpr.engine.initial import load_initial
from clpr.engine.step_keys import data_of, random_step_one, step_keys
from clpr.engine.twin import twin_source
from clpr.run import Checkpoint
from clpr.run.step_store import StepStore


@dataclass(frozen=True)
class TakenStep:
    state: Checkpoint  # after the step: model, teacher, memory, method and random state
    origin: str  # where it was trained, logged with the step
    evaluate: bool  # False: keep the recall row the state holds
    choose_memory: bool  # a random draw this run's memory policy chooses from again


class StepSource:
    def __init__(self, run, store: StepStore | None, at_start: bool) -> None:
        cfg = run.cfg
        self.run, self.store = run, store
        total = len(run.protocol.steps)
        self.twin = twin_source(cfg, total) if cfg.steps_from else None
        self.initial = None
        if cfg.initial_from and at_start and self.twin is None:
            self.initial = load_initial(cfg, run.method.place_kind)
        self._keys = None

    @property
    def keys(self) -> list[tuple[str, dict]]:
        if self._keys is None:
            run = self.run
            data = data_of(run.protocol, run.envs)
            self._keys = step_keys(run.cfg, run.method.place_kind, run.protocol, data)
        return self._keys

    def find(self, t: int, at_step_start: bool) -> TakenStep | None:
        """Step ``t`` (0-based) trained elsewhere; None: train it (``at_step_start`` False: a
        run resumed inside the step, which continues its own training)."""
        choose = self.run.memory_updater.policy.needs_embeddings
        if self.twin is not None:
            return TakenStep(self.twin.load_step(t + 1), f"steps_from {self.twin.path}", True,
                             False)  # fmt: skip
        if t == 0 and self.initial is not None:
            origin = f"initial_from {self.run.cfg.initial_from}"
            return TakenStep(self.initial, origin, False, choose)
        if self.store is None or not at_step_start:
            return None
        key, inputs = self.keys[t]
        if self.store.has(key):
            evaluate = t > 0 or all(self.store.has(k) for k, _ in self.keys)  # a twin's steps
            return TakenStep(self.store.load(key), self._origin(key), evaluate, False)
        if t == 0 and choose:  # a random draw of the same step 1, chosen from again
            drawn, _ = random_step_one(inputs)
            if self.store.has(drawn):
                return TakenStep(self.store.load(drawn), self._origin(drawn), False, True)
        return None

    def _origin(self, key: str) -> str:
        return f"store {self.store.path(key).resolve()}"

    def keep(self, t: int, state: Checkpoint, folder: Path) -> None:
        """A step this run trained, for the runs after it (the main rank's, once)."""
        if self.store is None or self.twin is not None:
            return
        key, inputs = self.keys[t]
        trained_by = {"folder": str(Path(folder).resolve()), "step": t + 1,
                      **machine.describe(self.run.device)}  # fmt: skip
        self.store.put(key, inputs, state, trained_by)
