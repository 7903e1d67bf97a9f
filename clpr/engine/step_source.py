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
from clpr.engine.step_keys import data_of, random_step_one, step_key, step_keys
from clpr.engine.twin import twin_source
from clpr.machine import numerics_of
from clpr.models.precision import precision_name
from clpr.run import Checkpoint
from clpr.run.step_store import StepStore


@dataclass(frozen=True)
class TakenStep:
    state: Checkpoint  # after the step: model, teacher, memory, method and random state
    origin: str  # where it was trained, logged with the step
    evaluate: bool  # False: keep the recall row the state holds
    choose_memory: bool  # a random draw this run's memory policy chooses from again


class StepSource:
    """``find(t)`` before step t, ``keep(t, ...)`` after a step trained here: each step's key
    chains on the key of the state the run holds (the step log's ``step_key`` of the step before,
    for a resumed run), with this machine's numerics."""

    def __init__(self, run, store: StepStore | None, at_start: bool) -> None:
        cfg = run.cfg
        self.run, self.store = run, store
        total = len(run.protocol.steps)
        self.twin = twin_source(cfg, total) if cfg.steps_from else None
        self.initial = None
        if cfg.initial_from and at_start and self.twin is None:
            self.initial = load_initial(cfg, run.method.place_kind)
        self._data = self._here = None
        self.current: tuple[str, dict] | None = None  # the key of the step being entered

    def _measured(self) -> tuple[dict, dict]:
        """(the data's hashes, this machine's numerics), computed once."""
        run = self.run
        if self._data is None:
            self._data = data_of(run.protocol, run.envs)
            here = machine.describe(run.device, precision=precision_name(run.model))
            self._here = numerics_of(here)
        return self._data, self._here

    def _key(self, t: int, previous: str | None) -> tuple[str, dict]:
        run = self.run
        return step_key(run.cfg, run.method.place_kind, run.protocol, t, *self._measured(),
                        previous=previous)  # fmt: skip

    def _previous(self, t: int) -> str | None:
        """The key of the state after step t - 1 (as this run logged it; else as computed)."""
        if t == 0:
            return None
        logged = self.run.folder.step_log().get(t, {}).get("step_key")
        return logged or self._key(t - 1, self._previous(t - 1))[0]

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
        if self.store is None:
            return None
        self.current = key, inputs = self._key(t, self._previous(t))
        if not at_step_start:
            return None
        if self.store.has(key):
            return TakenStep(self.store.load(key), self._origin(key), t > 0 or self._all_kept(),
                             False)  # fmt: skip
        if t == 0 and choose:  # a random draw of the same step 1, chosen from again
            drawn, _ = random_step_one(inputs)
            if self.store.has(drawn):
                return TakenStep(self.store.load(drawn), self._origin(drawn), False, True)
        return None

    def _all_kept(self) -> bool:
        """Every step of the run is in the store: it is a twin's, evaluating each step."""
        run = self.run
        keys = step_keys(run.cfg, run.method.place_kind, run.protocol, *self._measured())
        return all(self.store.has(key) for key, _ in keys)

    def _origin(self, key: str) -> str:
        return f"store {self.store.path(key).resolve()}"

    def step_key(self) -> str | None:
        """The key of the step just finished (for the step log), None without a store."""
        return self.current[0] if self.current is not None else None

    def keep(self, t: int, state: Checkpoint, folder: Path) -> None:
        """A step this run trained, for the runs after it (the main rank's, once)."""
        if self.store is None or self.twin is not None or self.current is None:
            return
        key, inputs = self.current
        trained_by = {"folder": str(Path(folder).resolve()), "step": t + 1,
                      **machine.describe(self.run.device)}  # fmt: skip
        self.store.put(key, inputs, state, trained_by)
