"""clpr's versioned ``.npz`` files: arrays plus a JSON ``meta`` entry (what it is, which
version), read with one-line errors naming the file. Prepared artifacts and place databases
share this reader; each checks its own schema and version on the returned meta."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from clpr.errors import ClprError


def read_versioned_npz(path: Path, what: str, hint: str = "") -> tuple[dict, dict]:
    """(meta, arrays) of ``path``; ``what`` names the kind of file in errors ("place
    database"), ``hint`` is appended to them ("; re-run clpr prepare"). No pickles."""
    path = Path(path)
    if not path.is_file():
        raise ClprError(f"{path}: {what} not found{hint}")
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
        meta = json.loads(str(arrays.pop("meta")))
    except Exception as exc:  # zip, json or key errors all mean a damaged file
        raise ClprError(f"{path}: unreadable {what} ({type(exc).__name__}){hint}") from None
    if not isinstance(meta, dict):
        raise ClprError(f"{path}: unreadable {what} (meta is not a mapping){hint}")
    return meta, arrays
