"""Turn a dataset into prepared artifacts: ``<out>/<env>.train.npz``, ``<env>.eval.npz`` and
``<out>/prepared.json`` (the index a protocol points at).

Datasets already in the PointNetVLAD format (the synthetic benchmark, Oxford, In-house) are read
in place. Raw-sensor datasets (MulRan, KITTI) are converted: their preprocessed clouds are written
under ``<out>/scans/<env>/``. Every environment records the root its scan paths resolve under, so
one prepared folder can hold environments of several datasets (``clpr prepare ... --add``): the
4-step protocol needs Oxford, MulRan and In-house side by side.

A new folder is built under a temporary name and appears only when complete; ``--add`` builds the
new environments in a hidden folder inside ``out`` and rewrites the index last, so a failure
leaves the folder as it was.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from clpr.data import pointnetvlad as pnv
from clpr.data.artifacts import (
    INDEX_FILE,
    environment_root,
    inputs_hash,
    load_eval_set,
    load_training_set,
    read_index,
    save_eval_set,
    save_training_set,
)
from clpr.data.layout import EnvironmentLayout
from clpr.data.tuples import build_eval_set, build_training_set
from clpr.errors import ClprError
from clpr.io.atomic import staging_dir, write_json

SCANS_DIR = "scans"  # converted clouds of raw-sensor datasets, inside the prepared folder


def chosen_environments(given: list[str], known, what: str, valid: str) -> list[str]:
    """The environments ``--env`` names, each once (every ``known`` one when none is named); the
    first unknown one refused in one line naming ``what`` it is and the ``valid`` names."""
    unknown = [e for e in given if e not in known]
    if unknown:
        raise ClprError(f"unknown {what} '{unknown[0]}'; valid: {valid}")
    return list(dict.fromkeys(given)) if given else list(known)


@dataclass(frozen=True)
class PrepareRequest:
    """What ``clpr prepare DATASET ROOT`` was asked for."""

    root: Path
    envs: list[str] | None = None  # --env (dataset-specific names)
    sequences: list[str] | None = None  # --seq (KITTI)
    workers: int = 2
    progress: bool = True
    # Dataset-specific choices that change the artifacts (recorded per environment, so a
    # --reuse with other choices rebuilds): MulRan ``preprocess``, KITTI ``position``.
    options: dict = field(default_factory=dict)


@dataclass(frozen=True)
class PreparedEnvironment:
    """One environment's sets, each ``(set, input CSVs, inputs hash)``, and where its scan paths
    resolve (for converted datasets, a folder inside the staging area until the move)."""

    train: tuple | None
    evaluation: tuple | None
    root: Path
    source: Path | None = None  # the raw dataset a converted environment came from
    options: dict = field(default_factory=dict)  # the choices it was built with
    # A benchmark's own evaluation beside clpr's (``clpr.eval.benchmarks``): its name and
    # parameters, e.g. Wild-Places' intra-sequence runs and thresholds.
    benchmark: dict = field(default_factory=dict)


def _runs(root: Path, layout: EnvironmentLayout, runs, folder: str, csv: str):
    scans = [pnv.list_run(root, layout.name, run, folder, csv) for run in runs]
    csvs = [f"{layout.name}/{run}/{csv}" for run in runs]
    return scans, csvs


def keep_scans(run: pnv.RunScans, keep: np.ndarray) -> pnv.RunScans:
    """The scans of ``run`` where ``keep`` is true (e.g. outside the test regions)."""
    idx = np.flatnonzero(keep)
    return pnv.RunScans(
        run.run, [run.rel_paths[i] for i in idx], run.timestamps[idx], run.positions[idx]
    )


def prepare_environment(
    root: Path,
    layout: EnvironmentLayout,
    env: str | None = None,
    train_keep: Callable[[np.ndarray], np.ndarray] | None = None,
    query_keep: Callable[[np.ndarray], np.ndarray] | None = None,
) -> PreparedEnvironment:
    """Reads the CSVs and lists scans of a PointNetVLAD-format environment; returns its sets.

    ``train_keep(positions) -> bool mask`` drops training scans (Oxford: those inside the test
    regions); ``query_keep`` marks which test scans are queries (all scans stay in the database,
    as in PointNetVLAD's ``generate_test_sets.py``).
    """
    env = env or layout.name
    train = None
    if layout.train_runs:
        scans, csvs = _runs(root, layout, layout.train_runs, layout.train_folder, layout.train_csv)
        if train_keep is not None:
            scans = [keep_scans(r, train_keep(r.positions)) for r in scans]
        ts = build_training_set(env, scans, layout.thresholds)
        train = (ts, csvs, inputs_hash(root, csvs, ts.rel_paths, pnv.CLOUD_BYTES))
    evaluation = None
    if layout.test_runs:
        scans, csvs = _runs(root, layout, layout.test_runs, layout.test_folder, layout.test_csv)
        queries = [query_keep(r.positions) for r in scans] if query_keep else None
        es = build_eval_set(env, layout.eval_style, scans, layout.thresholds, queries)
        rel = [p for r in es.runs for p in r.rel_paths]
        evaluation = (es, csvs, inputs_hash(root, csvs, rel, pnv.CLOUD_BYTES))
    return PreparedEnvironment(train, evaluation, Path(root))


# -- the index -----------------------------------------------------------------------------
def _entry(tmp: Path, env: str, prepared: PreparedEnvironment, root: Path, dataset: str) -> dict:
    entry: dict = {"dataset": dataset, "root": str(root)}
    if prepared.source is not None:
        entry["source"] = str(Path(prepared.source).resolve())
    if prepared.options:
        entry["options"] = dict(prepared.options)
    if prepared.benchmark:
        entry["benchmark"] = dict(prepared.benchmark)
    if prepared.train is not None:
        ts, csvs, digest = prepared.train
        save_training_set(tmp / f"{env}.train.npz", ts, csvs, digest)
        entry.update(train=f"{env}.train.npz", train_scans=len(ts))
        entry["thresholds"] = asdict(ts.thresholds)
    if prepared.evaluation is not None:
        es, csvs, digest = prepared.evaluation
        save_eval_set(tmp / f"{env}.eval.npz", es, csvs, digest)
        entry.update(
            eval=f"{env}.eval.npz",
            eval_style=es.style,
            eval_queries=es.num_queries(),
            thresholds=asdict(es.thresholds),
        )
    return entry


def refuse_clashes(index: dict, envs, out: Path, force: bool) -> None:
    """``--add`` never replaces an environment a folder already has unless asked (``force``)."""
    clash = [env for env in envs if env in index["environments"]]
    if clash and not force:
        raise ClprError(f"{out}: already has environment '{clash[0]}'; pass --force to replace it")


def _entries(tmp: Path, out: Path, dataset: str, results: dict) -> dict:
    """Save every environment's sets into ``tmp``; their index entries, roots as final."""
    return {
        env: _entry(tmp, env, p, _final_root(p.root, tmp, out), dataset)
        for env, p in results.items()
    }


def _final_root(root: Path, tmp: Path, out: Path) -> Path:
    """A root inside the staging area maps to the same place inside the final folder."""
    root, tmp = Path(root).resolve(), Path(tmp).resolve()
    if root == tmp or tmp in root.parents:
        return Path(out).resolve() / root.relative_to(tmp)
    return root


def _index(dataset: str, entries: dict) -> dict:
    roots = {e["root"] for e in entries.values()}
    index = {"schema": "clpr.prepared", "version": 2, "dataset": dataset}
    if len(roots) == 1:
        index["root"] = roots.pop()  # read by clpr < 0.2 tools; environments carry their own
    index["environments"] = entries
    return index


def write_prepared(
    out: Path,
    dataset: str,
    build: Callable[[Path], dict],
    force: bool = False,
    add: bool = False,
) -> dict:
    """Build the environments (``build(scans_dir) -> {env: PreparedEnvironment}``) and write
    them to ``out``: a new folder, or, with ``add``, next to the environments already there.
    Returns the index written."""
    out = Path(out)
    if add and (out / INDEX_FILE).is_file():
        return _add_to(out, dataset, build, force)
    with staging_dir(out, force=force) as tmp:
        index = _index(dataset, _entries(tmp, out, dataset, build(tmp / SCANS_DIR)))
        write_json(tmp / INDEX_FILE, index)
    return index


def _add_to(out: Path, dataset: str, build, force: bool) -> dict:
    index = read_index(out)
    tmp = Path(tempfile.mkdtemp(prefix=".add-", suffix=".partial", dir=out))
    try:
        results = build(tmp / SCANS_DIR)
        refuse_clashes(index, results, out, force)
        entries = _entries(tmp, out, dataset, results)
        for env in results:
            _move_into(tmp, out, env)
        merged = {**index["environments"], **entries}
        datasets = sorted({e.get("dataset", index.get("dataset", "")) for e in merged.values()})
        index = _index("+".join(datasets), merged)
        write_json(out / INDEX_FILE, index)  # last: until here the old index is intact
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return index


def _move_into(tmp: Path, out: Path, env: str) -> None:
    for name in (f"{env}.train.npz", f"{env}.eval.npz"):
        if (tmp / name).is_file():
            os.replace(tmp / name, out / name)
    scans = tmp / SCANS_DIR / env
    if scans.is_dir():
        target = out / SCANS_DIR / env
        target.parent.mkdir(exist_ok=True)
        if target.exists():  # replacing (--force): the old clouds of this environment go
            shutil.rmtree(target)
        os.replace(scans, target)


def is_fresh(
    out: Path, root: Path, envs: Iterable[str] | None = None, options: dict | None = None
) -> bool:
    """True when every artifact in ``out`` loads, matches its inputs, and was made from
    ``root`` (read in place, or converted from it) with the same ``options``."""
    try:
        index = read_index(out)
        source = str(Path(root).resolve())
        entries = index["environments"]
        if envs is not None and not set(envs) <= set(entries):
            return False
        for env, entry in entries.items():
            env_root = environment_root(index, env)
            if entry.get("source", str(env_root)) != source:
                return False
            if envs is not None and env in envs and entry.get("options", {}) != (options or {}):
                return False
            if "train" in entry:
                load_training_set(Path(out) / entry["train"], env_root)
            if "eval" in entry:
                load_eval_set(Path(out) / entry["eval"], env_root)
    except (OSError, KeyError, ClprError):
        return False
    return True


@dataclass(frozen=True)
class Number:
    """A numeric dataset option (``--crop-radius 30``): its default; values must exceed
    ``above``."""

    default: float
    above: float = 0.0


@dataclass(frozen=True)
class Text:
    """A free-text dataset option (``--test-location Town``) and its default."""

    default: str


def _number(dataset: str, key: str, value, spec: Number) -> float:
    flag = key.replace("_", "-")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ClprError(f"dataset '{dataset}': --{flag} must be a number, got '{value}'") from None
    if not np.isfinite(number) or number <= spec.above:
        raise ClprError(f"dataset '{dataset}': --{flag} must be > {spec.above:g}, got '{value}'")
    return number


def resolve_options(dataset: str, given: dict, valid: dict) -> dict:
    """``given`` checked against ``valid``: option -> choices (a tuple, the first the default),
    a ``Number`` or a ``Text``."""
    for key, value in given.items():
        if key not in valid:
            raise ClprError(f"dataset '{dataset}' takes no --{key.replace('_', '-')}")
        spec = valid[key]
        if isinstance(spec, tuple) and value not in spec:
            raise ClprError(
                f"dataset '{dataset}': --{key} must be {' or '.join(spec)}, got '{value}'"
            )
    out = {}
    for key, spec in valid.items():
        if isinstance(spec, Number):
            out[key] = _number(dataset, key, given[key], spec) if key in given else spec.default
        elif isinstance(spec, Text):
            out[key] = str(given.get(key, spec.default))
        else:
            out[key] = given.get(key, spec[0])
    return out


def _effective_options(dataset: str, preparer, request: PrepareRequest) -> dict:
    """The dataset's choices with their defaults filled in (a dataset without choices refuses
    any), so that a reuse check compares like with like."""
    resolve = getattr(preparer, "options", None)
    if resolve is None:
        if request.options:
            raise ClprError(f"dataset '{dataset}' takes no --{next(iter(request.options))}")
        return {}
    return resolve(request)


def prepare_dataset(
    dataset: str,
    request: PrepareRequest,
    out: Path,
    add: bool = False,
    force: bool = False,
    reuse: bool = False,
) -> tuple[dict, list[str], bool]:
    """``clpr prepare`` as a library call: (index, environment names, reused). ``reuse`` keeps an
    existing folder whose artifacts are fresh; ``add`` adds environments to an existing folder
    (one it already has only with ``force``); otherwise an existing folder is refused unless
    ``force``. Clashes are refused before any scan is converted."""
    from clpr import registry
    from clpr.io.atomic import refuse_existing

    preparer = registry.get("datasets", dataset)()
    request = replace(request, options=_effective_options(dataset, preparer, request))
    names = preparer.environments(request)
    out = Path(out)
    if reuse and out.exists() and is_fresh(out, request.root, names, request.options):
        return read_index(out), names, True
    if add and out.exists():
        refuse_clashes(read_index(out), names, out, force)
    else:
        refuse_existing(out, force or reuse)
    index = write_prepared(
        out, dataset, lambda scans_dir: preparer.prepare(request, scans_dir), force or reuse, add
    )
    return index, names, False
