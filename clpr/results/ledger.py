"""The ledger: a folder of result records, one file per cell, committed like code.

    <root>/<sweep>/sweep.yaml                          the sweep file the records belong to
    <root>/<sweep>/<backbone>/<row>/seed<N>.json       one finished cell
    <root>/earlier-machines/<machine>/<sweep>/...      records a cell run again on another
                                                       machine replaced, kept (a ledger of
                                                       their own, with the sweep file)

A sweep skips a cell whose record has the cell's definition; a record whose definition differs
(another schedule, another clpr default) is not this cell's and is replaced when the cell runs.
A record from another machine is kept, not replaced: a table finished on a new machine from its
own step 1s there shows the earlier machine's cells beside it.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterator
from pathlib import Path

import yaml

from clpr.errors import ClprError
from clpr.io.atomic import write_text
from clpr.results.machines import machine_of
from clpr.results.record import ResultRecord

SPEC_FILE = "sweep.yaml"
EARLIER = "earlier-machines"


def slug(text: str) -> str:
    text = text.lower()
    return "".join(c if c.isalnum() or c in "-_." else "-" for c in text).strip("-")


class Ledger:
    def __init__(self, root: Path) -> None:
        self.root = Path(root)

    def path(self, sweep: str, backbone: str, row: str, seed: int) -> Path:
        return self.root / slug(sweep) / slug(backbone) / slug(row) / f"seed{seed}.json"

    def get(self, sweep: str, backbone: str, row: str, seed: int) -> ResultRecord | None:
        path = self.path(sweep, backbone, row, seed)
        return read_record(path) if path.is_file() else None

    def put(self, record: ResultRecord) -> Path:
        """Write ``record`` at its cell's place; the record there from another machine is kept
        in that machine's ledger of earlier records first (``earlier``)."""
        c = record.cell
        path = self.path(c.sweep, c.backbone, c.row, c.seed)
        if path.is_file():
            before = read_record(path)
            if machine_of(before) != machine_of(record):
                self._keep_earlier(before)
        write_text(path, record.to_json())
        return path

    def earlier(self) -> list["Ledger"]:
        """The ledgers of records kept from earlier machines, one per machine, in name order."""
        root = self.root / EARLIER
        return [Ledger(p) for p in sorted(root.iterdir()) if p.is_dir()] if root.is_dir() else []

    def _keep_earlier(self, record: ResultRecord) -> None:
        c = record.cell
        kept = Ledger(self.root / EARLIER / machine_slug(machine_of(record)))
        spec = self.root / slug(c.sweep) / SPEC_FILE
        if spec.is_file() and not (kept.root / slug(c.sweep) / SPEC_FILE).is_file():
            write_text(kept.root / slug(c.sweep) / SPEC_FILE, spec.read_text())
        write_text(kept.path(c.sweep, c.backbone, c.row, c.seed), record.to_json())

    def write_spec(self, sweep: str, spec: dict) -> None:
        write_text(self.root / slug(sweep) / SPEC_FILE, yaml.safe_dump(spec, sort_keys=False))

    def sweeps(self) -> list[Path]:
        """The sweep folders of the ledger, in name order."""
        if not self.root.is_dir():
            raise ClprError(f"{self.root}: no ledger there (not a folder)")
        return sorted(p.parent for p in self.root.glob(f"*/{SPEC_FILE}"))  # [] while empty

    def records(self) -> Iterator[tuple[Path, ResultRecord]]:
        """Every record of the ledger with its path, in path order ([] while empty)."""
        for path in sorted(self.root.glob("*/*/*/seed*.json")):
            yield path, read_record(path)


def machine_slug(machine: str) -> str:
    """A folder name for a machine (``machine_of``): its CPU's name and a hash of the whole."""
    digest = hashlib.sha256(machine.encode()).hexdigest()[:8]
    return f"{slug(machine.split(' [')[0].split(',')[0])[:40]}-{digest}"


def read_record(path: Path) -> ResultRecord:
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ClprError(f"{path}: cannot read ({exc.strerror})") from None
    return ResultRecord.from_json(text, str(path))


def records_under(folder: Path) -> list[ResultRecord]:
    return [read_record(p) for p in sorted(Path(folder).rglob("seed*.json"))]
