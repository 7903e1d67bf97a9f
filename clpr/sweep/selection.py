"""Which cells of a sweep one ``clpr sweep`` process runs (``--backbone``, ``--seed``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from clpr.errors import ClprError
from clpr.results.spec import SweepSpec


@dataclass(frozen=True)
class CellSelection:
    """The cells one ``clpr sweep`` process runs (``--backbone``, ``--seed``): a sweep split over
    machines. The sweep file stays whole (its ledger entry names every backbone and seed, so
    the tables of the results page keep every column); None: all."""

    backbones: Optional[list[str]] = None
    seeds: Optional[list[int]] = None

    def check(self, spec: SweepSpec) -> None:
        for flag, asked, known in (("--backbone", self.backbones, [b.name for b in spec.backbones]),
                                   ("--seed", self.seeds, spec.seeds)):  # fmt: skip
            unknown = [a for a in asked or [] if a not in known]
            if unknown:
                raise ClprError(f"{flag} {unknown[0]}: not in the sweep ({spec.name})")

    def narrowed(self, spec: SweepSpec) -> SweepSpec:
        """A copy of ``spec`` with only the chosen backbones and seeds, whose cells are the
        chosen ones (a backbone and seed share no step 1 with another); no ledger is written
        from it."""
        chosen = self.backbones
        backbones = [b for b in spec.backbones if chosen is None or b.name in chosen]
        seeds = [s for s in spec.seeds if self.seeds is None or s in self.seeds]
        return spec.model_copy(update={"backbones": backbones, "seeds": seeds})
