"""A continual protocol as one validated data file: ordered steps, the environments trained and
evaluated at each, and each environment's thresholds and evaluation style.

Built-in protocols live in ``clpr/resources/protocols/*.yaml`` (``clpr list protocols``); any
other YAML file of the same shape can be passed by path.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal, Optional

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError, model_validator

from clpr.errors import ClprError

BUILTIN_DIR = Path(__file__).parent / "resources" / "protocols"


class EnvironmentEntry(BaseModel):
    model_config = ConfigDict(extra="forbid")
    style: Literal["multi_session", "single_session"]
    test_m: float
    train_positive_m: Optional[float] = None
    train_negative_m: Optional[float] = None
    time_window_s: Optional[float] = None
    # Prepared evaluation sets whose recalls are averaged (In-house = B.D., R.A., U.S.).
    eval_sets: Optional[list[str]] = None

    def sets(self, name: str) -> list[str]:
        return self.eval_sets or [name]


class Step(BaseModel):
    model_config = ConfigDict(extra="forbid")
    train: list[str]
    evaluate: list[str]


class Protocol(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str
    description: str = ""
    prepared: Optional[str] = None  # default artifact folder (clpr prepare output)
    environments: dict[str, EnvironmentEntry]
    steps: list[Step]

    @model_validator(mode="after")
    def _consistent(self) -> "Protocol":
        if not self.steps:
            raise ValueError("a protocol needs at least one step")
        trained: list[str] = []
        for i, step in enumerate(self.steps, start=1):
            for env in step.train + step.evaluate:
                if env not in self.environments:
                    raise ValueError(
                        f"step {i} names environment '{env}', not in environments "
                        f"({', '.join(self.environments)})"
                    )
            if not step.train:
                raise ValueError(f"step {i} trains nothing")
            again = [e for e in step.train if e in trained]
            if again:
                raise ValueError(f"step {i} trains '{again[0]}' again")
            trained += step.train
            missing = [e for e in trained if e not in step.evaluate]
            if missing:
                raise ValueError(
                    f"step {i} does not evaluate '{missing[0]}', trained so far "
                    "(forgetting needs every seen environment at every step)"
                )
        for env in trained:
            entry = self.environments[env]
            if entry.train_positive_m is None or entry.train_negative_m is None:
                raise ValueError(f"environment '{env}' is trained but has no train thresholds")
        return self

    def trained_environments(self) -> list[str]:
        return [e for s in self.steps for e in s.train]

    def evaluated_environments(self) -> list[str]:
        seen: list[str] = []
        for s in self.steps:
            seen += [e for e in s.evaluate if e not in seen]
        return seen


def builtin_protocols() -> dict[str, Path]:
    return {p.stem: p for p in sorted(BUILTIN_DIR.glob("*.yaml"))}


def load_protocol(name_or_path: str | Path) -> Protocol:
    path = Path(name_or_path)
    if not path.is_file():
        builtin = builtin_protocols()
        if str(name_or_path) not in builtin:
            raise ClprError(
                f"unknown protocol '{name_or_path}'; valid: {', '.join(builtin)} "
                "(or a path to a protocol YAML file)"
            )
        path = builtin[str(name_or_path)]
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ClprError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    try:
        return Protocol.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(x) for x in err["loc"]) or "(top level)"
        raise ClprError(f"{path}: {where}: {err['msg']}") from None


def check_prepared(protocol: Protocol, prepared: Path) -> None:
    """Every artifact the protocol needs exists in ``prepared`` with the protocol's thresholds."""
    index_path = Path(prepared) / "prepared.json"
    if not index_path.is_file():
        raise ClprError(
            f"{index_path}: not found; expected <prepared>/prepared.json from "
            f"`clpr prepare` (protocol '{protocol.name}')"
        )
    available = json.loads(index_path.read_text())["environments"]
    trained = set(protocol.trained_environments())
    for env in protocol.evaluated_environments() + sorted(trained):
        entry = protocol.environments[env]
        for name in entry.sets(env):
            if name not in available:
                raise ClprError(
                    f"{prepared}: protocol '{protocol.name}' needs environment "
                    f"'{name}', prepared has: {', '.join(sorted(available))}"
                )
            th = available[name]["thresholds"]
            if abs(th["test_m"] - entry.test_m) > 1e-9:
                raise ClprError(
                    f"{prepared}: environment '{name}' was prepared with test radius "
                    f"{th['test_m']} m, protocol '{protocol.name}' says {entry.test_m}"
                )
        if env in trained and "train" not in available.get(env, {}):
            raise ClprError(
                f"{prepared}: protocol '{protocol.name}' trains on '{env}' but "
                f"{env}.train.npz was not prepared"
            )
