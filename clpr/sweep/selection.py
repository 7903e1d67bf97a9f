"""Which cells of a sweep one ``clpr sweep`` process runs (``--backbone``, ``--seed``,
``--row``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from clpr.errors import ClprError
from clpr.results.spec import SweepSpec


@dataclass(frozen=True)
class CellSelection:
    """The cells one ``clpr sweep`` process runs (``--backbone``, ``--seed``): a sweep split over
    machines; ``--row`` (row titles): the rows a table finished on a new machine runs again
    there (a chosen row whose step 1 an unchosen row trains takes it from the store, or trains
    it). The sweep file stays whole (its ledger entry names every backbone, seed and row, so the
    tables of the results page keep every column); None: all."""

    backbones: Optional[list[str]] = None
    seeds: Optional[list[int]] = None
    rows: Optional[list[str]] = None

    def check(self, spec: SweepSpec) -> None:
        rows = [m.title() for m in spec.methods]
        for flag, asked, known in (("--backbone", self.backbones, [b.name for b in spec.backbones]),
                                   ("--seed", self.seeds, spec.seeds),
                                   ("--row", self.rows, rows)):  # fmt: skip
            unknown = [a for a in asked or [] if a not in known]
            if unknown:
                raise ClprError(f"{flag} {unknown[0]}: not in the sweep ({spec.name})")

    def narrowed(self, spec: SweepSpec) -> SweepSpec:
        """A copy of ``spec`` with only the chosen backbones, seeds and rows, whose cells are
        the chosen ones; no ledger is written from it. A name not in the sweep is refused."""
        self.check(spec)
        chosen = self.backbones
        backbones = [b for b in spec.backbones if chosen is None or b.name in chosen]
        seeds = [s for s in spec.seeds if self.seeds is None or s in self.seeds]
        methods = [m for m in spec.methods if self.rows is None or m.title() in self.rows]
        return spec.model_copy(update={"backbones": backbones, "seeds": seeds, "methods": methods})
