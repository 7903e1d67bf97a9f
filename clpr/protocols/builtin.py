"""Registers every built-in protocol file by its name."""

from clpr.protocol import builtin_protocols
from clpr.registry import register

for _name, _path in builtin_protocols().items():
    register("protocols", _name)(_path)
