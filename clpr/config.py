"""Typed run configuration: defaults in code, optional partial YAML, validated dotted overrides.

``load_config(path, ["optim.lr=1e-3", "backbone.name=pointnetvlad"])``. An unknown key or a value
of the wrong type is a one-line error naming the key; component parameters (``backbone.params``,
``method.params``) are validated by that component's own Params dataclass when it is built.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Literal, Optional

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from clpr.errors import ClprError
from clpr.io.yamlfile import read_yaml_mapping
from clpr.training.augment_params import AugmentConfig


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True)


class ComponentConfig(_Section):
    name: str
    params: dict[str, Any] = Field(default_factory=dict)


class MemoryConfig(_Section):
    pairs: int = Field(256, ge=0)  # anchor-positive pairs (InCloud / KDF: 256)
    # Share of each batch's pairs drawn from the memory (at least 2 pairs); null: the method's
    # own default (CCL, MICL: 0.5 as their code; others: none, memory items are ordinary items).
    share: Optional[float] = Field(None, gt=0, lt=1)
    # Which pairs are kept (clpr.training.memory_policies): random (InCloud / KDF) | loss_aware
    # (KDF+) | coverage (LifelongPR); policy_params: that policy's parameters.
    policy: str = "random"
    policy_params: dict[str, Any] = Field(default_factory=dict)


class TeacherConfig(_Section):
    # eval: the frozen previous model normalises with its running statistics (clpr's default);
    # train: with each batch's statistics, as InCloud, CCL and MICL's code leave it.
    mode: Literal["eval", "train"] = "eval"


class OptimConfig(_Section):
    lr: float = Field(1e-4, gt=0)  # the paper's value (InCloud's code uses 1e-3)
    weight_decay: float = Field(1e-3, ge=0)
    epochs: int = Field(60, ge=1)
    milestones: list[int] = Field(default_factory=lambda: [30])
    gamma: float = Field(0.1, gt=0)
    # Step 1 (metric learning only) may need longer to converge than later steps; train it until
    # its recall plateaus so that later drops are forgetting, not "still learning".
    initial_epochs: Optional[int] = Field(None, ge=1)  # [default: epochs]
    initial_milestones: Optional[list[int]] = None  # [default: milestones]

    def schedule(self, step: int) -> tuple[int, list[int]]:
        """(epochs, lr milestones) of a 0-based protocol step."""
        if step == 0:
            return (self.initial_epochs or self.epochs, self.initial_milestones or self.milestones)
        return self.epochs, self.milestones


class BatchConfig(_Section):
    initial: int = Field(16, ge=2)
    max: int = Field(256, ge=2)
    expansion_rate: float = Field(1.4, ge=1.0)
    expansion_threshold: float = Field(0.7, ge=0, le=1)  # grow when non-zero triplets < this
    # Clouds per backbone pass in training (0: the whole batch). Bounds the activation memory
    # (clpr.engine.split); batch norm then normalises each chunk on its own.
    split: int = Field(0, ge=0)


class LossConfig(_Section):
    margin: float = Field(0.2, gt=0)
    swap: bool = True
    mining: Literal["hard", "all"] = "hard"


def _section_of(name: str, source) -> type:
    """A config section with the fields, defaults and bounds of the dataclass ``source`` (its
    fields marked ``config: False`` left out)."""
    import dataclasses
    import typing

    from pydantic import create_model

    hints = typing.get_type_hints(source)
    fields = {
        f.name: (hints[f.name], Field(f.default, **{k: v for k, v in f.metadata.items()}))
        for f in dataclasses.fields(source)
        if f.metadata.get("config", True)
    }
    return create_model(name, __base__=_Section, **fields)


# The training augmentation's keys, defaults and bounds are its dataclass's (one declaration).
AugmentSection = _section_of("AugmentSection", AugmentConfig)


class CheckpointConfig(_Section):
    every_epochs: int = Field(1, ge=0)  # last.pt after every N epochs (0: only between steps)


class EvalConfig(_Section):
    batch: int = Field(32, ge=1)
    # Learning curves: Recall@1 after every N epochs of a step (0: off), of the environments
    # trained so far (seen) or of the step's own (current); learning_curve.csv in the run folder.
    # Evaluation changes nothing the training reads: a run with curves equals one without.
    curve_every: int = Field(0, ge=0)
    curve_environments: Literal["seen", "current"] = "seen"


class RunConfig(_Section):
    seed: int = 0
    device: str = "auto"  # auto | cpu | cuda | cuda:N
    # bf16 autocast of the backbones (auto: where the CPU/GPU has native bf16 matmuls);
    # losses and optimizer state stay fp32. Measured in docs/benchmarks.md.
    precision: Literal["fp32", "bf16", "auto"] = "fp32"
    protocol: str = "synth-4step"
    prepared: Optional[str] = None  # artifact folder [default: the protocol's]
    backbone: ComponentConfig = Field(default_factory=lambda: ComponentConfig(name="minkloc3d"))
    method: ComponentConfig = Field(default_factory=lambda: ComponentConfig(name="finetune"))
    memory: MemoryConfig = Field(default_factory=MemoryConfig)
    teacher: TeacherConfig = Field(default_factory=TeacherConfig)
    optim: OptimConfig = Field(default_factory=OptimConfig)
    batch: BatchConfig = Field(default_factory=BatchConfig)
    loss: LossConfig = Field(default_factory=LossConfig)
    augment: AugmentSection = Field(default_factory=AugmentSection)
    eval: EvalConfig = Field(default_factory=EvalConfig)
    checkpoint: CheckpointConfig = Field(default_factory=CheckpointConfig)
    # Start from the step-1 checkpoint of another run of the same protocol, backbone and seed
    # instead of training step 1 again (methods share their initial model, as in the paper).
    initial_from: Optional[str] = None
    # Take every step from another finished run that trained what this one would (it differs
    # only in the method's evaluation-only parameters, e.g. KDF's fusion) and evaluate each
    # with this run's method instead of training again (clpr.engine.twin).
    steps_from: Optional[str] = None


def _set_dotted(data: dict, dotted: str, value: Any) -> None:
    keys = dotted.split(".")
    node = data
    for key in keys[:-1]:
        node = node.setdefault(key, {})
        if not isinstance(node, dict):
            raise ClprError(f"override '{dotted}': '{key}' is not a section")
    node[keys[-1]] = value


def _merged(base: dict, update: dict) -> dict:
    out = dict(base)
    for key, value in update.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict) and key != "params":
            out[key] = _merged(out[key], value)
        else:  # component params are replaced as a whole: they belong to the named component
            out[key] = value
    return out


def parse_override(text: str) -> tuple[str, Any]:
    if "=" not in text:
        raise ClprError(f"override '{text}' must look like key.sub=value")
    key, raw = text.split("=", 1)
    try:
        value = yaml.safe_load(raw) if raw != "" else ""
    except yaml.YAMLError:
        value = raw
    return key.strip(), value


def _validation_error(exc: ValidationError, source: str) -> ClprError:
    err = exc.errors()[0]
    where = ".".join(str(x) for x in err["loc"])
    if err["type"] == "extra_forbidden":
        section = RunConfig
        for part in err["loc"][:-1]:
            field = section.model_fields.get(str(part))
            section = field.annotation if field and isinstance(field.annotation, type) else None
            if section is None or not issubclass(section, BaseModel):
                break
        valid = ", ".join(section.model_fields) if section else ""
        return ClprError(f"{source}: unknown config key '{where}'; valid here: {valid}")
    return ClprError(f"{source}: config key '{where}': {err['msg']} (got {err.get('input')!r})")


def load_config(path: str | Path | None = None, overrides: list[str] | None = None) -> RunConfig:
    data: dict = {}
    source = "config"
    if path is not None:
        path = Path(path)
        source = str(path)
        data = read_yaml_mapping(path, "config file", "a mapping of sections")
    # Start from the defaults so that a partial section ("method.params.x=1") keeps the rest.
    data = _merged(RunConfig().model_dump(), data)
    for text in overrides or []:
        key, value = parse_override(text)
        _set_dotted(data, key, value)
    try:
        return RunConfig.model_validate(data)
    except ValidationError as exc:
        raise _validation_error(exc, source) from None


def resolve_device(name: str):
    """``auto`` -> the first CUDA device when torch sees one, else the CPU. No literal 'cuda'
    anywhere else in clpr: the device comes from here."""
    import torch

    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        device = torch.device(name)
    except RuntimeError:
        raise ClprError(f"config key 'device': unknown device '{name}'") from None
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ClprError(f"config key 'device': '{name}' requested but torch sees no CUDA device")
    return device


# Settings that only observe a run: a run with learning curves trains exactly as one without
# (tests/test_curve.py), so what defines a run (a record's definition, a sweep's reuse of a
# finished run, a changed sweep file) leaves them out.
OBSERVING = {"eval": ("curve_every", "curve_environments")}


def without_observing(data: dict) -> dict:
    """A dumped run config with the observing settings at their defaults (reset, not removed:
    a run without curves keeps the definition it had)."""
    out = dict(data)
    for section, keys in OBSERVING.items():
        if isinstance(out.get(section), dict):
            fields = RunConfig.model_fields[section].annotation.model_fields
            reset = {k: fields[k].default for k in keys if k in out[section]}
            out[section] = {**out[section], **reset}
    return out


def step_one_config(cfg) -> str:
    """What step 1 depends on: the whole resolved config (backbone, seed, schedule, precision,
    a row's overrides ...) but the method and what only a continual step reads."""
    data = cfg.model_dump(
        exclude={
            "method": True,
            "teacher": True,
            "memory": {"share", "policy", "policy_params"},  # choices made after step 1
            "eval": set(OBSERVING["eval"]),  # curves do not change training
            "initial_from": True,
            "steps_from": True,
            "optim": True,  # only its step-1 part below: later steps' epochs are not step 1's
        }
    )
    epochs, milestones = cfg.optim.schedule(0)
    keep = cfg.optim.model_dump(include={"lr", "weight_decay", "gamma"})
    data["optim"] = {**keep, "step_1": [epochs, milestones]}
    return json.dumps(data, sort_keys=True, default=str)
