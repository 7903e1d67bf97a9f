"""A sweep's cells against the results ledger (``clpr.results.ledger``).

* A cell whose record in the ledger has the cell's definition is *recorded*: it is not trained
  again, on this machine or another.
* Pairing stays honest when a machine change loses a seed's steps halfway: a cell that still
  has to run needs the steps it takes from its source (``Cell.source``) on this machine; when
  the source is recorded but its folder is gone, the source trains those steps again (all of
  them: it runs again and is recorded again), taking what the store of trained steps still
  holds. A cell starts from a step 1 trained here only if it has the weights the recorded cells
  of that step 1 continued from (``step_one.sha256``): otherwise (other code, another CPU) the
  new cell would pair with none of them and each of them would train again after it, so the
  sweep stops, naming both hashes and the ways on (``other_step_one``). Recorded cells left on
  other step-1 weights than their trainer's here run again at the end (``stale``), as do those
  that took every step of a cell that ran again here to other results. ``clpr results``
  refuses records that do not pair.
* A cell whose definition another sweep's record has (Table V's KDF row is Table II's) is that
  record, copied to this sweep's place with ``notes.copied_from`` naming it (``adopt``): a cell
  two sweeps share trains once, and a machine that lost its run folder does not train it again.
  Only a record that pairs is copied: its step-1 weights are those of this sweep's records of the
  same step 1 and of that step 1 on this machine, where either is known (another sweep may have
  trained the same row from another step 1, e.g. on another CPU), and it ran on the machine of
  this sweep's records of its seed (this machine where there are none): a copy carries its
  machine, and a claim pairs cells of one machine only. A run reused from another folder
  (``--reuse-from``) that ran on another machine than those records is refused in one line.
* ``elsewhere_again`` (``clpr sweep --rerun-elsewhere``): the ledger as this machine's records
  only. A cell recorded on another machine is not recorded here: it trains again (the ledger
  keeps the record it replaces, ``Ledger.put``), pairs and is copied only with records of this
  machine; a cell recorded on this machine stays recorded, so the sweep resumes as any other.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from clpr.errors import ClprError
from clpr.protocol import load_protocol
from clpr.results.collect import definition_of, record_of_run, step_one_of
from clpr.results.ledger import Ledger
from clpr.results.machines import machine_of
from clpr.results.record import Cell as LedgerCell
from clpr.results.record import ResultRecord
from clpr.run import RunFolder
from clpr.sweep.cells import source_has_them


def ledger_cell(spec, cell) -> LedgerCell:
    """How the ledger names a sweep cell: sweep, backbone, row title and group, seed."""
    m = cell.method
    return LedgerCell(spec.name, cell.backbone.name, m.title(), m.group, cell.seed)


class SweepLedger:
    def __init__(self, ledger: Ledger, spec, prepared: Path, elsewhere_again: bool = False):
        self.ledger, self.spec, self.prepared = ledger, spec, prepared
        self.elsewhere_again = elsewhere_again
        self._here: dict[str | None, str] = {}  # this machine as machine_of names it, by precision
        self._definitions: dict[str, str] = {}
        self._by_definition: dict[str, list[tuple[Path, ResultRecord]]] | None = None  # read once
        self._paired: dict[tuple, str] | None = None  # this sweep's step-1 hash by pairing key
        self.unpaired: dict[str, str] = {}  # cell name: the record adopt left, and why

    def name_of(self, cell) -> LedgerCell:
        return ledger_cell(self.spec, cell)

    def definition_sha256(self, cell) -> str:
        if cell.name not in self._definitions:
            protocol = load_protocol(cell.protocol).model_dump()
            data = definition_of(cell.config.model_dump(), protocol, self.prepared)
            self._definitions[cell.name] = data["sha256"]
        return self._definitions[cell.name]

    def get(self, cell) -> ResultRecord | None:
        c = self.name_of(cell)
        record = self.ledger.get(c.sweep, c.backbone, c.row, c.seed)
        return record if record is None or self._counts(record) else None

    def _counts(self, record: ResultRecord) -> bool:
        """Whether this sweep run sees ``record``: always, or (``elsewhere_again``) when it ran
        on this machine."""
        if not self.elsewhere_again:
            return True
        precision = next((s.get("precision") for s in record.steps if s.get("cpu")), None)
        if precision not in self._here:
            self._here[precision] = machine_here(record)
        return machine_of(record) == self._here[precision]

    def recorded(self, cell) -> ResultRecord | None:
        """The cell's record, if it has this cell's definition."""
        record = self.get(cell)
        if record is not None and record.definition_sha256 == self.definition_sha256(cell):
            return record
        return None

    def adopt(self, cell, step_one_here=lambda: None) -> ResultRecord | None:
        """Another sweep's record with this cell's definition that pairs here, copied to this
        cell's place (the first in path order); None when no other sweep has one.
        ``step_one_here()``: the hash of the step-1 weights this cell would continue from on
        this machine, None when they are not here (asked only when another sweep has a record)."""
        for path, record in self._records_by_definition().get(self.definition_sha256(cell), []):
            if record.cell.sweep == self.spec.name:
                continue
            where = path.relative_to(self.ledger.root).as_posix()
            theirs = record.step_one["sha256"]
            ours = self._step_one_of_pair(record, step_one_here())
            if ours is not None and ours != theirs:
                why = f"{where} continued from step 1 {theirs[:12]}, this sweep's from {ours[:12]}"
                self.unpaired.setdefault(cell.name, why)
                continue
            mine = self._machine_of_seed(cell) or machine_here(record)
            if machine_of(record) != mine:
                why = f"{where} ran on {machine_of(record)}, this sweep's cells on {mine}"
                self.unpaired.setdefault(cell.name, why)
                continue
            copy = dataclasses.replace(
                record, cell=self.name_of(cell), notes={**record.notes, "copied_from": where}
            )
            self.ledger.put(copy)
            self._paired_step_ones().setdefault(copy.pairing_key, copy.step_one["sha256"])
            return copy
        return None

    def _step_one_of_pair(self, record: ResultRecord, step_one_here: str | None) -> str | None:
        """The step-1 hash a copy of ``record`` must have: this sweep's records', else the
        weights here; None when neither is known."""
        return self._paired_step_ones().get(record.pairing_key) or step_one_here

    def _paired_step_ones(self) -> dict[tuple, str]:
        if self._paired is None:
            self._paired = {}
            for found in self._records_by_definition().values():
                for _, record in found:
                    if record.cell.sweep == self.spec.name:
                        self._paired.setdefault(record.pairing_key, record.step_one["sha256"])
        return self._paired

    def _records_by_definition(self) -> dict[str, list[tuple[Path, ResultRecord]]]:
        if self._by_definition is None:
            self._by_definition = {}
            for path, record in self.ledger.records():
                if self._counts(record):
                    self._by_definition.setdefault(record.definition_sha256, []).append(
                        (path, record)
                    )
        return self._by_definition

    def path(self, cell) -> Path:
        c = self.name_of(cell)
        return self.ledger.path(c.sweep, c.backbone, c.row, c.seed)

    def put(self, cell) -> Path:
        """The record of a cell that finished here (or of a run reused from elsewhere, refused
        when it ran on another machine than this sweep's records of its seed)."""
        record = record_of_run(cell.folder, self.name_of(cell))
        mine = self._machine_of_seed(cell)
        if cell.reused and mine is not None and machine_of(record) != mine:
            raise ClprError(
                f"{cell.folder} (reused for {cell.name}) ran on {machine_of(record)}, this "
                f"sweep's seed-{cell.seed} cells on {mine}: they would not pair; run it here "
                f"(drop it from reuse_from) or finish the sweep on that machine"
            )
        return self.ledger.put(record)

    def _machine_of_seed(self, cell) -> str | None:
        """The machine of this sweep's records of the cell's backbone and seed (the one with
        the most records), None when it has none."""
        c = self.name_of(cell)
        counts: dict[str, int] = {}
        for found in self._records_by_definition().values():
            for _, r in found:
                if (r.cell.sweep, r.cell.backbone, r.cell.seed) == (c.sweep, c.backbone, c.seed):
                    counts[machine_of(r)] = counts.get(machine_of(r), 0) + 1
        return max(counts, key=counts.get) if counts else None

    def write_spec(self) -> None:
        how_run = {"base_dir", "prepared", "reuse_from", "reuse_sweeps", "config", "resources",
                   "order", "ledger", "report"}  # fmt: skip
        keep = self.spec.model_dump(mode="json", exclude=how_run)  # what it measures
        self.ledger.write_spec(self.spec.name, keep)


def machine_here(like: ResultRecord) -> str:
    """This machine as ``machine_of`` names a record's, with ``like``'s precision (one
    definition resolves ``precision: auto`` alike on one CPU)."""
    from clpr.machine import describe

    precision = next((s.get("precision") for s in like.steps if s.get("cpu")), None)
    here = describe("cpu", precision=precision)
    return machine_of(dataclasses.replace(like, steps=[here]))


def step_one_trainer(cell):
    """The cell whose step 1 ``cell`` continues from: its own, or its sources'."""
    while cell.source is not None:
        cell = cell.source
    return cell


def runs_now(cell, skipped: set[str]) -> bool:
    """A cell this sweep run trains: not skipped as recorded, or trained again for others."""
    return cell.name not in skipped or cell.until_step is not None


def steps_missing(cell, skipped: set[str]) -> int:
    """How many steps a cell that runs now takes from a source that is skipped as recorded and
    neither has them on this machine nor trains them again now (0: none missing)."""
    source = cell.source
    if source is None or not runs_now(cell, skipped) or source.name not in skipped:
        return 0
    if (source.until_step or 0) >= cell.shared_steps:
        return 0
    return 0 if source_has_them(cell) else cell.shared_steps


def step_one_hash(folder: Path, hashes: dict[str, str]) -> str:
    """The hash of the step-1 weights in ``folder``, read once per folder (``hashes``: the
    sweep run's, which trains each step 1 at most once)."""
    key = str(folder)
    if key not in hashes:
        hashes[key] = step_one_of(folder, {"initial_from": None})["sha256"]
    return hashes[key]


def _step_one_here(cell, skipped: set[str]):
    """The step-1 trainer of a cell if this sweep run trained that step 1 and it is on disk."""
    first = step_one_trainer(cell)
    if not runs_now(first, skipped) or not RunFolder(first.folder).has_step(1):
        return None
    return first


def stale(cells, skipped: set[str], records: dict[str, ResultRecord], hashes: dict) -> list:
    """Recorded cells that continued from other step-1 weights than those their step-1 trainer
    has on this machine now (it ran again, or trained its first steps again, on another CPU);
    a recorded trainer whose own record has other step-1 weights is one of them."""
    out = []
    for cell in cells:
        if cell.name not in skipped or (first := _step_one_here(cell, skipped)) is None:
            continue
        if step_one_hash(first.folder, hashes) != records[cell.name].step_one["sha256"]:
            out.append(cell)
    return out


def other_step_one(
    cell, cells, skipped: set[str], records: dict[str, ResultRecord], hashes: dict
) -> None:
    """Before ``cell`` starts from a step 1 trained here by another cell: refuse when recorded
    cells of that step 1 (its trainer's own record included) continued from other weights."""
    first = _step_one_here(cell, skipped)
    if first is None or first is cell:
        return
    shared = [c for c in cells if c.name in skipped and c.name in records
              and step_one_trainer(c) is first]  # fmt: skip
    if not shared:
        return
    here = step_one_hash(first.folder, hashes)
    other = [c for c in shared if records[c.name].step_one["sha256"] != here]
    if other:
        theirs = records[other[0].name].step_one["sha256"]
        raise ClprError(
            f"{first.name}: its step 1 trained here ({here[:12]}) is not the one "
            f"{len(other)} recorded cells continued from ({theirs[:12]}: "
            f"{', '.join(c.name for c in other)}), so {cell.name} would not pair with them; "
            f"restore those weights (a run folder holding them, in reuse_from) or train those "
            f"cells again (--rerun --seed {cell.seed})"
        )


def refused_start(starting, cell, running: int, echo) -> ClprError | None:
    """``starting(cell)``'s refusal, said at once: an executor starts no cell after it, lets its
    ``running`` cells end and be recorded (hours, maybe), then raises it."""
    try:
        starting(cell)
    except ClprError as exc:
        if running:
            echo(f"[sweep] stopping: {exc}; the {running} running cell(s) finish first")
        return exc
    return None
