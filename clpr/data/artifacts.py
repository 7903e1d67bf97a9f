"""Versioned prepared artifacts (``clpr prepare`` output): one ``.npz`` per set, written atomically.

Each file embeds its schema name and version, the thresholds, and a hash of the inputs it was made
from (the location CSVs plus the scans' relative paths and sizes). Loading refuses a file of
another schema version, and, given the dataset root, one whose inputs have changed since.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from clpr.data.layout import Thresholds
from clpr.data.records import EvalRun, EvalSet, Neighbours, TrainingSet
from clpr.errors import ClprError
from clpr.io.atomic import atomic_write
from clpr.io.versioned_npz import read_versioned_npz

SCHEMA_VERSION = 1
TRAIN_SCHEMA = "clpr.training_set"
EVAL_SCHEMA = "clpr.eval_set"
INDEX_FILE = "prepared.json"  # what clpr prepare wrote: the environments and their files


def inputs_hash(
    root: Path, csv_paths: list[str], rel_paths: list[str], scan_bytes: int | None = None
) -> str:
    """Hash of what a set was made from; cheap enough for 22k Oxford scans (stat, not read).
    With ``scan_bytes`` (at prepare time) a scan of another size is refused here, naming the
    file, instead of when training reads it: the size is already at hand."""
    digest = hashlib.sha256()
    for rel in sorted(csv_paths):
        path = root / rel
        if not path.is_file():
            return f"missing:{rel}"
        digest.update(rel.encode() + b"\0" + path.read_bytes())
    for rel in rel_paths:
        path = root / rel
        size = path.stat().st_size if path.is_file() else -1
        if scan_bytes is not None and size != scan_bytes:
            raise ClprError(
                f"{path}: scan file not found"
                if size < 0
                else f"{path}: expected {scan_bytes} bytes, got {size}; the scan is truncated "
                "or not a PointNetVLAD cloud (nothing was prepared)"
            )
        digest.update(f"{rel}\0{size}\n".encode())
    return digest.hexdigest()


def _meta(
    schema: str, env: str, thresholds: Thresholds, csvs: list[str], digest: str, **extra
) -> np.ndarray:
    meta = {
        "schema": schema,
        "version": SCHEMA_VERSION,
        "env": env,
        "thresholds": asdict(thresholds),
        "input_csvs": csvs,
        "inputs_sha256": digest,
        **extra,
    }
    return np.array(json.dumps(meta))


def _save(path: Path, arrays: dict) -> None:
    with atomic_write(path, "wb") as handle:
        np.savez(handle, **arrays)


def save_training_set(path: Path, ts: TrainingSet, csvs: list[str], digest: str) -> None:
    _save(
        path,
        {
            "meta": _meta(
                TRAIN_SCHEMA, ts.env, ts.thresholds, csvs, digest, run_names=ts.run_names
            ),
            "rel_paths": np.array(ts.rel_paths),
            "timestamps": ts.timestamps,
            "positions": ts.positions,
            "runs": ts.runs,
            "pos_indptr": ts.positives.indptr,
            "pos_indices": ts.positives.indices,
            "nonneg_indptr": ts.non_negatives.indptr,
            "nonneg_indices": ts.non_negatives.indices,
        },
    )


def save_eval_set(path: Path, es: EvalSet, csvs: list[str], digest: str) -> None:
    arrays = {
        "meta": _meta(
            EVAL_SCHEMA,
            es.env,
            es.thresholds,
            csvs,
            digest,
            style=es.style,
            run_names=[r.name for r in es.runs],
        )
    }
    for k, run in enumerate(es.runs):
        arrays[f"run{k}_rel_paths"] = np.array(run.rel_paths)
        arrays[f"run{k}_timestamps"] = run.timestamps
        arrays[f"run{k}_positions"] = run.positions
    for (q, d), nb in es.matches.items():
        arrays[f"match_{q}_{d}_indptr"] = nb.indptr
        arrays[f"match_{q}_{d}_indices"] = nb.indices
    _save(path, arrays)


def _open(path: Path, schema: str, root: Path | None) -> tuple[dict, dict]:
    path = Path(path)
    if not path.is_file():
        raise ClprError(f"{path}: prepared artifact not found; run clpr prepare first")
    meta, arrays = read_versioned_npz(path, "prepared artifact", "; re-run clpr prepare")
    if meta.get("schema") != schema:
        raise ClprError(f"{path}: is a '{meta.get('schema')}' artifact, expected '{schema}'")
    if meta.get("version") != SCHEMA_VERSION:
        raise ClprError(
            f"{path}: stale artifact (schema v{meta.get('version')}, this clpr reads "
            f"v{SCHEMA_VERSION}); re-run clpr prepare"
        )
    if root is not None:
        rel_paths = _all_rel_paths(arrays)
        if inputs_hash(Path(root), meta["input_csvs"], rel_paths) != meta["inputs_sha256"]:
            raise ClprError(
                f"{path}: stale artifact: the scans or CSVs under {root} changed "
                "since it was prepared; re-run clpr prepare"
            )
    return meta, arrays


def _all_rel_paths(arrays: dict) -> list[str]:
    keys = sorted((k for k in arrays if k.endswith("rel_paths")), key=_run_key)
    return [str(p) for k in keys for p in arrays[k]]


def _run_key(key: str) -> int:
    return -1 if key == "rel_paths" else int(key[3 : key.index("_")])


def load_training_set(path: Path, root: Path | None = None) -> TrainingSet:
    meta, a = _open(path, TRAIN_SCHEMA, root)
    return TrainingSet(
        env=meta["env"],
        thresholds=Thresholds(**meta["thresholds"]),
        rel_paths=[str(p) for p in a["rel_paths"]],
        timestamps=a["timestamps"],
        positions=a["positions"],
        runs=a["runs"],
        run_names=list(meta["run_names"]),
        positives=Neighbours(a["pos_indptr"], a["pos_indices"]),
        non_negatives=Neighbours(a["nonneg_indptr"], a["nonneg_indices"]),
    )


def load_eval_set(path: Path, root: Path | None = None) -> EvalSet:
    meta, a = _open(path, EVAL_SCHEMA, root)
    runs = [
        EvalRun(
            name,
            [str(p) for p in a[f"run{k}_rel_paths"]],
            a[f"run{k}_timestamps"],
            a[f"run{k}_positions"],
        )
        for k, name in enumerate(meta["run_names"])
    ]
    matches = {}
    for key in a:
        if key.startswith("match_") and key.endswith("_indptr"):
            q, d = (int(x) for x in key.split("_")[1:3])
            matches[(q, d)] = Neighbours(a[key], a[f"match_{q}_{d}_indices"])
    return EvalSet(meta["env"], meta["style"], Thresholds(**meta["thresholds"]), runs, matches)


def read_index(prepared: Path) -> dict:
    path = Path(prepared) / INDEX_FILE
    if not path.is_file():
        raise ClprError(f"{path}: not found; is {prepared} a clpr prepare output?")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ClprError(f"{path}: not valid JSON ({exc.msg}); re-run clpr prepare") from None


def environment_root(index: dict, env: str) -> Path:
    """Where the scans of ``env`` live (per environment; older indexes have one root)."""
    entry = index["environments"][env]
    return Path(entry.get("root") or index["root"])


def evaluable_environments(index: dict) -> list[str]:
    """The environments of a prepared folder that have an evaluation set."""
    return sorted(name for name, entry in index["environments"].items() if entry.get("eval"))


def load_environment_eval_set(
    prepared: Path, env: str, index: dict | None = None
) -> tuple[EvalSet, Path, Path]:
    """(evaluation set, scan root, its file) of one environment of a prepared folder; an
    environment without one is an error naming the folder and what it has. ``index``: the
    folder's ``read_index``, for a caller that has read it already."""
    prepared = Path(prepared)
    index = read_index(prepared) if index is None else index
    available = evaluable_environments(index)
    if env not in available:
        raise ClprError(
            f"--env {env}: {prepared} has no evaluation set for it "
            f"(has: {', '.join(available) or 'none'})"
        )
    path = prepared / index["environments"][env]["eval"]
    root = environment_root(index, env)
    return load_eval_set(path, root), root, path
