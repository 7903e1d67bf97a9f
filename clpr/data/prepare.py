"""Turn a benchmark root into prepared artifacts: ``<out>/<env>.train.npz``, ``<env>.eval.npz``
and ``<out>/prepared.json`` (the index a protocol points at). The whole folder is built under a
temporary name and appears only when complete."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from clpr.data import pointnetvlad as pnv
from clpr.data.artifacts import (
    inputs_hash,
    load_eval_set,
    load_training_set,
    save_eval_set,
    save_training_set,
)
from clpr.data.layout import EnvironmentLayout
from clpr.data.tuples import build_eval_set, build_training_set
from clpr.errors import ClprError
from clpr.io.atomic import staging_dir, write_json

INDEX_FILE = "prepared.json"


def _runs(root: Path, layout: EnvironmentLayout, runs, folder: str, csv: str):
    scans = [pnv.list_run(root, layout.name, run, folder, csv) for run in runs]
    csvs = [f"{layout.name}/{run}/{csv}" for run in runs]
    return scans, csvs


def prepare_environment(root: Path, layout: EnvironmentLayout):
    """Pure-ish: reads the CSVs and lists scans, returns the sets and their input hashes."""
    train = None
    if layout.train_runs:
        scans, csvs = _runs(root, layout, layout.train_runs, layout.train_folder, layout.train_csv)
        ts = build_training_set(layout.name, scans, layout.thresholds)
        train = (ts, csvs, inputs_hash(root, csvs, ts.rel_paths))
    scans, csvs = _runs(root, layout, layout.test_runs, layout.test_folder, layout.test_csv)
    es = build_eval_set(layout.name, layout.eval_style, scans, layout.thresholds)
    rel = [p for r in es.runs for p in r.rel_paths]
    return train, (es, csvs, inputs_hash(root, csvs, rel))


def write_prepared(out: Path, root: Path, dataset: str, results: dict, force: bool) -> Path:
    """``results[env] = (train or None, eval)`` as returned by ``prepare_environment``."""
    index = {
        "schema": "clpr.prepared",
        "version": 1,
        "dataset": dataset,
        "root": str(Path(root).resolve()),
        "environments": {},
    }
    with staging_dir(out, force=force) as tmp:
        for env, (train, evaluation) in results.items():
            entry = {}
            if train is not None:
                ts, csvs, digest = train
                save_training_set(tmp / f"{env}.train.npz", ts, csvs, digest)
                entry["train"] = f"{env}.train.npz"
                entry["train_scans"] = len(ts)
            es, csvs, digest = evaluation
            save_eval_set(tmp / f"{env}.eval.npz", es, csvs, digest)
            entry.update(
                eval=f"{env}.eval.npz",
                eval_style=es.style,
                eval_queries=es.num_queries(),
                thresholds=asdict(es.thresholds),
            )
            index["environments"][env] = entry
        write_json(tmp / INDEX_FILE, index)
    return out


def is_fresh(out: Path, root: Path) -> bool:
    """True when every artifact in ``out`` loads and matches the current inputs under ``root``."""
    index_path = Path(out) / INDEX_FILE
    try:
        index = json.loads(index_path.read_text())
        if Path(index["root"]) != Path(root).resolve():
            return False
        for entry in index["environments"].values():
            if "train" in entry:
                load_training_set(Path(out) / entry["train"], root)
            load_eval_set(Path(out) / entry["eval"], root)
    except (OSError, KeyError, json.JSONDecodeError, ClprError):
        return False
    return True
