"""The sweep file (YAML), validated: what to run and which tables to render.

    name: table2-synth
    protocol: synth-4step
    config: configs/synth-small-minkloc3d.yaml   # base run config (relative to the sweep file)
    overrides: [optim.epochs=12]                 # applied to every cell
    methods:                                     # group: triplet | contrastive (Table II rows)
      - {name: finetune}
      - {name: kdf, params: {divergence: kl}, label: "KDF (KL)"}
      - {name: incloud, overrides: [teacher.mode=train], label: "InCloud (BN train)"}
      - {name: joint, protocol: synth-joint, label: Joint}   # a row on its own protocol
    backbones:
      - {name: minkloc3d, params: {voxel_size: 0.02}}
    seeds: [0]
    order: row           # each row's seeds before the next row (default seed: by seed)
    tables: [methods, generalization, cost]   # cost: step-1 recall and minutes per cell
    resources: {cpus: 1, gpus: 0, processes: 1}  # per cell (Ray's request; data parallel)
    reuse_sweeps: [table2-synth]   # sweeps sharing cells with this one (see below)

Cells sharing (backbone, seed, place-recognition loss) share step 1: the first trains it, the
others start from its checkpoint (``initial_from``), which gives the same result as training it
again (tests/test_engine.py) in a fraction of the time. ``reuse_sweeps`` names other sweeps
whose folders, beside this sweep's (``runs/sweeps/NAME``), hold cells and step 1s this one
shares: ``clpr sweep`` reuses their finished runs as ``reuse_from`` would.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal, Optional

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from clpr.errors import ClprError
from clpr.io.yamlfile import read_yaml_mapping
from clpr.report.summary import label_of

TABLES = ("methods", "generalization", "cost", "environments", "data")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class MethodEntry(_Strict):
    name: str
    params: dict[str, Any] = Field(default_factory=dict)
    label: Optional[str] = None
    group: Literal["triplet", "contrastive"] = "triplet"
    overrides: list[str] = Field(default_factory=list)  # config key=value for this row's cells
    # A row on another protocol than the sweep's, over the same prepared data: the joint
    # bound of Table II (``protocol: synth-joint``, every environment in one step).
    protocol: Optional[str] = None

    def title(self) -> str:
        return self.label or label_of({"name": self.name, "params": self.params})

    def slug(self) -> str:
        from clpr.results.ledger import slug

        return slug(self.title())


class BackboneEntry(_Strict):
    name: str
    params: dict[str, Any] = Field(default_factory=dict)


class CellResources(_Strict):
    """What one cell asks for: CPUs (also its torch threads) and GPUs and memory (from a Ray
    cluster, ``--executor ray``), and its data-parallel processes (every executor)."""

    cpus: float = Field(1.0, gt=0)
    gpus: float = Field(0.0, ge=0)
    memory_gb: Optional[float] = Field(None, gt=0)
    # data-parallel processes per cell (torchrun; one GPU each where there are GPUs): the local
    # pool gives each worker this many of --devices, Ray asks for this many GPUs at least
    processes: int = Field(1, ge=1)
    # torch threads per cell of the local pool (0: the cores shared by the jobs; ``clpr sweep
    # --background``: 1)
    threads: int = Field(0, ge=0)


class SweepSpec(_Strict):
    name: str
    protocol: str
    config: Optional[str] = None
    prepared: Optional[str] = None
    overrides: list[str] = Field(default_factory=list)
    methods: list[MethodEntry]
    backbones: list[BackboneEntry]
    seeds: list[int] = Field(default_factory=lambda: [0])
    tables: list[str] = Field(default_factory=lambda: ["methods"])
    share_initial: bool = True
    # The order cells run in: ``seed`` (every row of a seed before the next seed) or ``row``
    # (every seed of a row before the next row: a sweep spread over sessions gets its first
    # rows' seed spread, which a claim needs, before its last rows start).
    order: Literal["seed", "row"] = "seed"
    # The row the paired differences are taken to (a method's label/title; default: the last).
    reference: Optional[str] = None
    # What the sweep measures, for the generated results page (clpr results).
    description: Optional[str] = None
    # Claims about its rows, evaluated seed by seed (clpr.results.claims), e.g.
    # "F[KDF] <= 0.17 * F[Fine-tuning]".
    claims: list[str] = Field(default_factory=list)
    resources: CellResources = Field(default_factory=CellResources)
    # Sweep (or run) folders whose finished runs are reused: a cell equal to a finished run
    # there is that run, a step 1 trained there is not trained again.
    reuse_from: list[str] = Field(default_factory=list)
    # Sweeps, by name, whose folders beside this one's are reused the same way; one not run yet
    # (no folder there) has nothing to reuse.
    reuse_sweeps: list[str] = Field(default_factory=list)
    # The results ledger finished cells are recorded in and recorded cells are skipped from
    # (relative to where the sweep runs; null: neither read nor written, e.g. the demo).
    ledger: Optional[str] = "results"
    # The HTML report with every finished cell's retrieval maps beside the tables.
    report: bool = True
    base_dir: Path = Path(".")  # the sweep file's folder (set by load_sweep)

    @field_validator("tables")
    @classmethod
    def _known_tables(cls, value: list[str]) -> list[str]:
        unknown = [t for t in value if t not in TABLES]
        if unknown:
            raise ValueError(f"unknown table '{unknown[0]}'; valid: {', '.join(TABLES)}")
        return value

    @field_validator("claims")
    @classmethod
    def _parsed_claims(cls, value: list[str]) -> list[str]:
        from clpr.results.claims import parse_claim

        for text in value:
            try:
                parse_claim(text)
            except ClprError as exc:
                raise ValueError(str(exc)) from None
        return value

    @field_validator("reuse_sweeps")
    @classmethod
    def _sweep_names(cls, value: list[str]) -> list[str]:
        for name in value:
            if not name or "/" in name or "\\" in name or name in {".", ".."}:
                raise ValueError(f"'{name}' is not a sweep name (a folder name, no path)")
        return value

    @field_validator("methods", "backbones", "seeds")
    @classmethod
    def _not_empty(cls, value: list) -> list:
        if not value:
            raise ValueError("must not be empty")
        return value

    @model_validator(mode="after")
    def _rows_named_exist(self) -> "SweepSpec":
        """A reference or claim naming no row fails when the file is read, not when the tables
        are rendered after hours of training."""
        from clpr.results.claims import parse_claim

        rows = [m.title() for m in self.methods]
        named = [("reference", self.reference)] if self.reference is not None else []
        for text in self.claims:
            claim = parse_claim(text)
            named += [(f"claim '{text}'", side.row) for side in (claim.left, claim.right)]
        for where, row in named:
            if row not in rows:
                raise ValueError(f"{where}: no row '{row}'; rows: {', '.join(rows)}")
        return self

    def reused_folders(self, folder: Path, given: list[Path]) -> list[str]:
        """The folders to reuse runs from when this sweep runs in ``folder``: ``given`` (the
        file's ``reuse_from`` and ``clpr sweep --reuse-from``), then the existing folders of
        ``reuse_sweeps`` beside ``folder``."""
        beside = [folder.parent / name for name in self.reuse_sweeps]
        named = [p for p in beside if p.is_dir() and p.resolve() != folder.resolve()]
        return [str(p) for p in dict.fromkeys([*given, *named])]

    def config_path(self) -> Optional[Path]:
        """The base config; a relative path is relative to the sweep file."""
        if self.config is None:
            return None
        path = Path(self.config)
        return path if path.is_absolute() else self.base_dir / path


BUILTIN_DIR = Path(__file__).resolve().parents[2] / "sweeps"


def load_sweep(path: str | Path) -> SweepSpec:
    path = Path(path)
    if not path.is_file() and (BUILTIN_DIR / f"{path}.yaml").is_file():
        path = BUILTIN_DIR / f"{path}.yaml"  # a shipped sweep by name
    data = read_yaml_mapping(path, "sweep file")
    try:
        spec = SweepSpec.model_validate({**data, "base_dir": path.parent})
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(x) for x in err["loc"])
        message = err["msg"].removeprefix("Value error, ")
        where = f" '{where}':" if where else ""
        raise ClprError(f"{path}:{where} {message}") from None
    return spec
