"""Readers for the InCloud / PointNetVLAD / MinkLoc3D pickles, converted to clpr's records.

Those pickles reference ``datasets.oxford.TrainingTuple`` (a class of the InCloud tree) and hold
absolute paths of the machine that made them. We remap the class with ``Unpickler.find_class`` and
re-root each path onto the user's dataset root. Only plain containers, numpy arrays and that one
class are allowed: anything else in the pickle is refused rather than executed.
"""

from __future__ import annotations

import pickle
from pathlib import Path, PurePosixPath, PureWindowsPath

import numpy as np

from clpr.data import layout
from clpr.data import pointnetvlad as pnv
from clpr.data.layout import Thresholds
from clpr.data.pointnetvlad import RunScans
from clpr.data.records import EvalRun, EvalSet, Neighbours, TrainingSet
from clpr.data.tuples import build_eval_set
from clpr.errors import ClprError


class LegacyTrainingTuple:
    """Stand-in for ``datasets.oxford.TrainingTuple``: accepts whatever state the pickle has."""

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)


_ALLOWED = {
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"),
    ("numpy._core.multiarray", "scalar"),
    ("collections", "OrderedDict"),
    ("builtins", "set"),
    ("builtins", "frozenset"),
}


class _LegacyUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str):
        if name == "TrainingTuple":  # datasets.oxford, misc.utils, ... across the forks
            return LegacyTrainingTuple
        if (module, name) in _ALLOWED:
            return super().find_class(module, name)
        raise pickle.UnpicklingError(f"refusing to load {module}.{name}")


def _unpickle(path: Path):
    if not path.is_file():
        raise ClprError(f"{path}: pickle not found")
    try:
        with path.open("rb") as handle:
            return _LegacyUnpickler(handle).load()
    except (pickle.UnpicklingError, EOFError, AttributeError, ValueError, ImportError) as exc:
        raise ClprError(f"{path}: not a readable PointNetVLAD/InCloud pickle ({exc})") from None


def reroot(path: str, root: Path, source: Path) -> str:
    """Map a stored (often absolute, foreign) path to one relative to ``root`` that exists.

    Tries the path as given, then ever shorter suffixes of it, so ``/home/x/data/oxford/r1/a.bin``
    resolves to ``oxford/r1/a.bin`` under the user's root.
    """
    parts = (PureWindowsPath(path) if "\\" in path else PurePosixPath(path)).parts
    parts = [p for p in parts if p not in ("/", "\\") and not p.endswith(":\\")]
    for start in range(len(parts)):
        rel = "/".join(parts[start:])
        if (root / rel).is_file():
            return rel
    raise ClprError(f"{source}: scan path '{path}' not found under {root} (tried every suffix)")


def _field(entry, name: str, source: Path, key):
    value = entry.get(name) if isinstance(entry, dict) else getattr(entry, name, None)
    if value is None:
        raise ClprError(f"{source}: entry {key} has no '{name}' field")
    return value


def read_training_pickle(path: Path, root: Path, env: str, thresholds: Thresholds) -> TrainingSet:
    """An InCloud ``TrainingTuple`` pickle or an original PointNetVLAD query dict."""
    path = Path(path)
    data = _unpickle(path)
    if not isinstance(data, dict) or not data:
        raise ClprError(f"{path}: expected a non-empty dict of training tuples")
    keys = sorted(data)
    if keys != list(range(len(keys))):
        raise ClprError(f"{path}: training tuple keys are not 0..{len(keys) - 1}")
    rel, stamps, positions, positives, non_negatives = [], [], [], [], []
    for k in keys:
        e = data[k]
        file = _field(e, "rel_scan_filepath" if not isinstance(e, dict) else "query", path, k)
        rel.append(reroot(str(file), root, path))
        stamps.append(int(_timestamp(e, file)))
        positions.append(_position(e, path, k))
        positives.append(np.asarray(_field(e, "positives", path, k), dtype=np.int64))
        non_negatives.append(_non_negatives(e, len(keys), k, path))
    pos = np.asarray(positions, dtype=np.float64)
    return TrainingSet(
        env,
        thresholds,
        rel,
        np.asarray(stamps, np.int64),
        pos,
        Neighbours.from_lists(positives),
        Neighbours.from_lists(non_negatives),
        np.zeros(len(rel), np.int64),
        ["all"],
    )


def _timestamp(entry, file) -> int:
    value = entry.get("timestamp") if isinstance(entry, dict) else getattr(entry, "timestamp", None)
    if value is not None:
        return int(value)
    stem = PurePosixPath(str(file).replace("\\", "/")).stem
    return int(stem) if stem.isdigit() else 0


def _position(entry, path: Path, key) -> list[float]:
    if not isinstance(entry, dict):
        return [float(x) for x in _field(entry, "position", path, key)]
    return [float(_field(entry, "northing", path, key)), float(_field(entry, "easting", path, key))]


def _non_negatives(entry, n: int, key: int, path: Path) -> np.ndarray:
    if not isinstance(entry, dict):
        return np.asarray(_field(entry, "non_negatives", path, key), dtype=np.int64)
    # The original PointNetVLAD dicts store negatives; non-negatives are the complement (+ self).
    negatives = np.asarray(_field(entry, "negatives", path, key), dtype=np.int64)
    mask = np.ones(n, dtype=bool)
    mask[negatives] = False
    mask[key] = True
    return np.flatnonzero(mask)


def read_eval_pickles(
    database: Path, query: Path, root: Path, env: str, thresholds: Thresholds
) -> EvalSet:
    """PointNetVLAD multi-session ``*_evaluation_{database,query}.pickle`` pairs.

    As ``generate_test_sets.py`` writes them: per run, the database pickle holds every scan of
    the run and the query pickle the scans inside the test regions (keys renumbered 0..m-1),
    each with, for every run j (its own included), the indices of its true matches in database
    j. Each query is located in its own run's database by its path, so clpr's runs are the
    database runs and a run's scans that are not queries have no matches (not evaluated). A
    query pickle listing the same scans as the database (InCloud's re-exports) reads the same."""
    db_runs, q_runs = _unpickle(Path(database)), _unpickle(Path(query))
    if not isinstance(db_runs, list) or not isinstance(q_runs, list) or len(db_runs) != len(q_runs):
        raise ClprError(f"{query}: expected a list of runs matching {database}")
    runs, matches = [], {}
    for k, db in enumerate(db_runs):
        runs.append(_eval_run(f"run{k}", db, root, Path(database)))
    for q, qs in enumerate(q_runs):
        rows = _query_rows(db_runs[q], qs, q, Path(query))
        for d in range(len(db_runs)):
            if d == q:
                continue
            lists = [np.zeros(0, np.int64)] * len(runs[q])
            for key, row in rows.items():
                found = np.asarray(qs[key].get(d, []), dtype=np.int64)
                if len(found) and (found.min() < 0 or found.max() >= len(runs[d])):
                    raise ClprError(
                        f"{query}: run {q} query {key} lists database index "
                        f"{int(found.max())} of run {d}, which has {len(runs[d])} scans"
                    )
                lists[row] = found
            matches[(q, d)] = Neighbours.from_lists(lists)
    return EvalSet(env, "multi_session", thresholds, runs, matches)


def _query_rows(db: dict, qs: dict, run: int, source: Path) -> dict:
    """{query key: index of that scan in its own run's database}, matched by stored path."""
    if not isinstance(qs, dict):
        raise ClprError(f"{source}: run {run} is not a dict of queries")
    index = {str(db[i]["query"]): row for row, i in enumerate(sorted(db))}
    rows = {}
    for key in sorted(qs):
        path = str(_field(qs[key], "query", source, key))
        if path not in index:
            raise ClprError(
                f"{source}: run {run} query {key} ('{path}') is not a scan of that run's "
                "database pickle"
            )
        rows[key] = index[path]
    return rows


def read_sequence_pickle(path: Path, root: Path, env: str, thresholds: Thresholds) -> EvalSet:
    """A MulRan/KITTI chronological ``*_evaluation_database.pickle`` (single-session)."""
    seq = _unpickle(Path(path))
    if not isinstance(seq, dict) or not seq:
        raise ClprError(f"{path}: expected a non-empty dict of scans")
    run = _eval_run(Path(path).stem, seq, root, Path(path))
    scans = RunScans(run.name, run.rel_paths, run.timestamps, run.positions)
    return build_eval_set(env, "single_session", [scans], thresholds)


def _eval_run(name: str, entries: dict, root: Path, source: Path) -> EvalRun:
    keys = sorted(entries)
    rel = [reroot(str(entries[i]["query"]), root, source) for i in keys]
    pos = np.array([[float(entries[i]["northing"]), float(entries[i]["easting"])] for i in keys])
    # MulRan pickles store seconds; clpr keeps microseconds as Oxford's file names do.
    stamps = [
        int(round(float(entries[i]["timestamp"]) * 1e6))
        if "timestamp" in entries[i]
        else _timestamp({}, entries[i]["query"])
        for i in keys
    ]
    return EvalRun(name, rel, np.asarray(stamps, np.int64), pos.reshape(-1, 2))


# Which thresholds a pickle's environment is evaluated with (In-house uses Oxford's).
FAMILY_THRESHOLDS = {
    "oxford": layout.OXFORD_THRESHOLDS,
    "mulran": layout.MULRAN_THRESHOLDS,
    "kitti": layout.KITTI_THRESHOLDS,
}


def import_pickles(
    root: Path,
    env: str,
    family: str,
    out: Path,
    train: Path | None = None,
    database: Path | None = None,
    *,
    query: Path | None = None,
    force: bool = False,
) -> tuple[TrainingSet | None, EvalSet]:
    """``clpr import-pickles`` as a library call: the pickles converted into a prepared folder
    ``out`` holding environment ``env`` (thresholds of ``family``); an existing folder is
    refused unless ``force``. Returns the sets written."""
    from clpr.data.artifacts import inputs_hash
    from clpr.data.prepare import PreparedEnvironment, write_prepared
    from clpr.io.atomic import refuse_existing

    if family not in FAMILY_THRESHOLDS:
        raise ClprError(f"unknown family '{family}'; valid: {', '.join(FAMILY_THRESHOLDS)}")
    if database is None:
        raise ClprError("--database is required (the evaluation pickle)")
    root, out = Path(root), Path(out)
    refuse_existing(out, force)
    th = FAMILY_THRESHOLDS[family]
    ts = read_training_pickle(train, root, env, th) if train else None
    es = (
        read_eval_pickles(database, query, root, env, th)
        if query
        else read_sequence_pickle(database, root, env, th)
    )
    size = pnv.CLOUD_BYTES  # a truncated scan is refused now, not when training reads it
    train_entry = (ts, [], inputs_hash(root, [], ts.rel_paths, size)) if ts else None
    eval_entry = (es, [], inputs_hash(root, [], [p for r in es.runs for p in r.rel_paths], size))
    prepared = PreparedEnvironment(train_entry, eval_entry, root)
    write_prepared(out, f"pickles:{family}", lambda _: {env: prepared}, force)
    return ts, es
