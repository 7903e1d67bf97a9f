"""A continual protocol as one validated data file: ordered steps, the environments trained and
evaluated at each, and each environment's thresholds and evaluation style.

Built-in protocols live in ``clpr/resources/protocols/*.yaml`` (``clpr list protocols``); any
other YAML file of the same shape can be passed by path.
"""

from __future__ import annotations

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
    # How to make this environment's artifacts, shown when they are missing.
    prepare: Optional[str] = None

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


def _how(protocol: Protocol, env: str) -> str:
    hint = protocol.environments[env].prepare
    return f"; make it with: {hint}" if hint else ""


def _missing(protocol: Protocol, env: str, what: str, prepared: Path) -> ClprError:
    return ClprError(f"{prepared}: protocol '{protocol.name}' needs {what}{_how(protocol, env)}")


def prepared_folder(protocol: Protocol, *choices) -> Path:
    """The prepared folder a run uses: the first given of ``choices`` (a command line option,
    a config's or sweep's ``prepared``), else the protocol's default. The one fallback the CLI,
    the engine's resume and the sweep share."""
    for choice in choices:
        if choice:
            return Path(choice)
    return Path(protocol.prepared or "")


def check_prepared(protocol: Protocol, prepared: Path) -> None:
    """Every artifact the protocol needs exists in ``prepared`` with the protocol's thresholds,
    and every environment's scan folder is where the index says; a missing piece is named with
    the command that makes it (the protocol's ``prepare`` hint)."""
    from clpr.data.artifacts import INDEX_FILE, environment_root, read_index

    index_path = Path(prepared) / INDEX_FILE
    if not index_path.is_file():
        raise ClprError(
            f"{index_path}: not found; expected the output folder of `clpr prepare` "
            f"(protocol '{protocol.name}')" + _how(protocol, protocol.steps[0].train[0])
        )
    index = read_index(prepared)
    available = index["environments"]
    trained = set(protocol.trained_environments())
    for env in protocol.evaluated_environments():
        entry = protocol.environments[env]
        for name in entry.sets(env):
            if "eval" not in available.get(name, {}):
                have = ", ".join(sorted(available)) or "nothing"
                raise _missing(
                    protocol, env, f"environment '{name}' (evaluation set; prepared has {have})",
                    Path(prepared),
                )  # fmt: skip
            th = available[name]["thresholds"]
            if abs(th["test_m"] - entry.test_m) > 1e-9:
                raise ClprError(
                    f"{prepared}: environment '{name}' was prepared with test radius "
                    f"{th['test_m']} m, protocol '{protocol.name}' says {entry.test_m}"
                )
    for env in sorted(trained):
        if "train" not in available.get(env, {}):
            raise _missing(protocol, env, f"training tuples of '{env}' ({env}.train.npz)", prepared)
    for entry in available.values():
        for key in ("train", "eval"):
            if key in entry and not (Path(prepared) / entry[key]).is_file():
                raise ClprError(f"{Path(prepared) / entry[key]}: listed in {index_path}, not found")
    needed = {
        s for e in protocol.evaluated_environments() for s in protocol.environments[e].sets(e)
    }
    for name in sorted(needed | trained):
        root = environment_root(index, name)
        if not root.is_dir():
            raise ClprError(
                f"{root}: scan folder of '{name}' not found (moved since `clpr prepare`?); "
                "re-run clpr prepare"
            )


def _register_builtin() -> None:
    from clpr.registry import register

    for name, path in builtin_protocols().items():
        register("protocols", name)(path)


_register_builtin()
