"""Names users type, mapped to factories: backbones, methods, datasets, protocols, memory
policies.

A plain dict per kind plus a decorator. Modules register themselves on import; ``load_all``
imports every module of the registering packages (pkgutil), so adding a component never means
editing a list in a second file; the protocols register themselves from ``clpr.protocol``, which
ships them. An import error there is raised, not swallowed.
"""

from __future__ import annotations

import importlib
import pkgutil
from typing import Callable

from clpr.errors import ClprError

KINDS = ("backbones", "methods", "datasets", "protocols", "memory_policies")
_REGISTRY: dict[str, dict[str, object]] = {kind: {} for kind in KINDS}
# Packages whose modules register components; those not written yet are simply absent.
_PACKAGES = {
    "backbones": "clpr.models.backbones",
    "methods": "clpr.methods",
    "datasets": "clpr.datasets",
    "protocols": "clpr.protocol",  # a module: it registers the YAML files it ships
    "memory_policies": "clpr.training.memory_policies",
}
_SINGULAR = {"memory_policies": "memory policy"}


def _one(kind: str) -> str:
    return _SINGULAR.get(kind, kind[:-1])


def register(kind: str, name: str) -> Callable:
    def decorator(obj):
        table = _REGISTRY[kind]
        if name in table and table[name] is not obj:
            raise RuntimeError(f"{_one(kind)} '{name}' registered twice")
        table[name] = obj
        return obj

    return decorator


def load_all() -> None:
    for package in _PACKAGES.values():
        try:
            pkg = importlib.import_module(package)
        except ModuleNotFoundError as exc:
            if exc.name and package.startswith(exc.name):  # package not written yet
                continue
            raise
        for info in pkgutil.iter_modules(getattr(pkg, "__path__", [])):
            importlib.import_module(f"{package}.{info.name}")


def names(kind: str) -> list[str]:
    load_all()
    return sorted(_REGISTRY[kind])


def get(kind: str, name: str):
    load_all()
    table = _REGISTRY[kind]
    if name not in table:
        valid = ", ".join(sorted(table)) or "(none registered)"
        raise ClprError(f"unknown {_one(kind)} '{name}'; valid: {valid}")
    return table[name]


def validated_params(label: str, params_cls, params: dict):
    """``params_cls(**params)`` with unknown keys refused in one line naming ``label`` (e.g.
    "method 'kdf'") and the valid ones: every component validates its parameters alike."""
    import dataclasses

    valid = {f.name for f in dataclasses.fields(params_cls)}
    unknown = sorted(set(params) - valid)
    if unknown:
        raise ClprError(
            f"{label}: unknown parameter(s) {', '.join(unknown)}; "
            f"valid: {', '.join(sorted(valid)) or '(none)'}"
        )
    return params_cls(**params)
