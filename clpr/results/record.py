"""A result record: what defines a finished run, what it produced, where and how long.

One small JSON per run (a few KB), written and read only here. ``definition`` is everything
that decides the numbers (protocol, backbone, method with its resolved parameters, seed,
schedule, precision, the whole resolved config as a canonical hash, the prepared data's
identity), so that two records with the same ``definition_sha256`` are the same experiment.
``step_one`` names the step-1 weights the run continued from (a hash of them): records of one
seed pair only on the same step 1.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field

import numpy as np

from clpr.errors import ClprError
from clpr.run.checkpoint import weights_sha256  # noqa: F401  (records name step-1 weights)

FORMAT = "clpr.result"
VERSION = 1


def canonical_sha256(data) -> str:
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass
class Cell:
    """How the ledger names a record: the sweep, the backbone, the row's title and its group."""

    sweep: str
    backbone: str
    row: str
    group: str
    seed: int


@dataclass
class ResultRecord:
    cell: Cell
    definition: dict
    produced: dict
    step_one: dict  # {"sha256", "place_kind", "from"}: the step-1 weights this run continued
    steps: list[dict]  # per step: train_s, eval_s and the machine it ran on
    versions: dict
    format: str = FORMAT
    version: int = VERSION
    notes: dict = field(default_factory=dict)

    @property
    def definition_sha256(self) -> str:
        return self.definition["sha256"]

    @property
    def row_sha256(self) -> str:
        """The definition without the seed: records of one row, averaged over seeds, share it."""
        return self.definition["row_sha256"]

    @property
    def pairing_key(self) -> tuple:
        """Records of one sweep with one key must have continued from the same step-1 weights:
        backbone, seed, loss kind and the step 1's definition."""
        return (self.cell.backbone, self.cell.seed, self.step_one["place_kind"],
                self.definition["step_one_sha256"])  # fmt: skip

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=1, sort_keys=True, allow_nan=False) + "\n"

    @classmethod
    def from_json(cls, text: str, where: str) -> "ResultRecord":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ClprError(f"{where}: not a result record (invalid JSON: {exc.msg})") from None
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise ClprError(f"{where}: not a result record (format is not '{FORMAT}')")
        if data.get("version") != VERSION:
            raise ClprError(
                f"{where}: result record version {data.get('version')!r}; this clpr reads "
                f"version {VERSION}"
            )
        try:
            cell = Cell(**data.pop("cell"))
            return cls(cell=cell, **data)
        except (KeyError, TypeError) as exc:
            message = f"{where}: result record with missing or unknown keys ({exc})"
            raise ClprError(message) from None


# -- the definition ------------------------------------------------------------------------------
PATHS = ("prepared", "initial_from", "steps_from")  # where a run's inputs were on its machine


def definition(config: dict, protocol: dict, prepared_index: dict, method_params: dict) -> dict:
    """From the resolved run config (a dict), the protocol it ran and the prepared index.
    Machine-dependent paths (``prepared``, ``initial_from``, ``steps_from``) are replaced by
    what they stand for: the prepared data's identity, and nothing (a shared step 1 is the same
    step 1, a twin's steps are the steps this run would train). What
    only observes the run (learning curves) is left at its defaults: a row's seeds may differ
    in how often they were observed."""
    from clpr.config import RunConfig, step_one_config, without_observing

    config = without_observing(config)
    cfg = {k: v for k, v in config.items() if k not in PATHS}
    cfg["method"] = {"name": config["method"]["name"], "params": method_params}

    data = {
        "protocol": {"name": protocol.get("name"), "sha256": canonical_sha256(protocol)},
        "prepared_sha256": prepared_identity(prepared_index),
        "config_sha256": canonical_sha256(cfg),
    }
    defaults = RunConfig().model_dump()
    defaults = {k: v for k, v in defaults.items() if k not in PATHS}
    optim = RunConfig.model_validate(config).optim
    summary = {
        "backbone": config["backbone"],
        "method": cfg["method"],
        "seed": config["seed"],
        "schedule": {"step_1": list(optim.schedule(0)), "later": list(optim.schedule(1))},
        "precision": config.get("precision"),
        "differs_from_defaults": _differences(cfg, defaults),
    }
    data.update(summary)
    # what step 1 depends on (records that share it continued from one step 1 per seed)
    step_one = json.loads(step_one_config(RunConfig.model_validate(config)))
    step_one.pop("prepared", None)
    step_one.pop("seed", None)
    data["step_one_sha256"] = canonical_sha256(step_one)
    unseeded = {**data, "seed": None, "config_sha256": canonical_sha256({**cfg, "seed": None})}
    unseeded["differs_from_defaults"] = {
        k: v for k, v in data["differs_from_defaults"].items() if k != "seed"
    }
    data["row_sha256"] = canonical_sha256(unseeded)
    data["sha256"] = canonical_sha256(data)
    return data


def prepared_identity(index: dict) -> str:
    """The prepared data without where it lies: dataset, environments, thresholds, sizes."""

    def strip(value):
        if isinstance(value, dict):
            return {k: strip(v) for k, v in value.items() if k != "root"}
        return value

    return canonical_sha256(strip(index))


def _differences(config: dict, defaults: dict, prefix: str = "") -> dict:
    out = {}
    for key in sorted(set(config) | set(defaults)):
        mine, theirs = config.get(key), defaults.get(key)
        name = f"{prefix}{key}"
        if isinstance(mine, dict) and isinstance(theirs, dict) and key != "params":
            out.update(_differences(mine, theirs, name + "."))
        elif mine != theirs:
            out[name] = mine
    return out


def _finite(value):
    if value is None:
        return None
    value = float(value)
    return None if not np.isfinite(value) else round(value, 4)
