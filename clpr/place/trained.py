"""A finished run's model evaluated on any prepared environment (``clpr eval``).

The model after a step (default: the last), described exactly as the run's own evaluation did
(``PlaceRecognizer``: the method's ``describe``, fused where the method fuses), on the evaluation
sets of a prepared folder — e.g. a synthetic run on prepared KITTI sequences, or a real-data run
on another dataset. Returns per-environment results; writing them is the caller's (the CLI's).
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

from clpr.data.artifacts import evaluable_environments, load_environment_eval_set, read_index
from clpr.errors import ClprError
from clpr.eval.benchmark_runner import Described, benchmark_results
from clpr.eval.runner import EnvironmentResult, describe_runs, score_with_outcomes
from clpr.place.recognizer import PlaceRecognizer


def evaluate_trained(
    run_dir: Path,
    prepared: Path,
    envs: list[str] | None = None,
    step: int | None = None,
    device: str = "auto",
    batch: int = 32,
    *,
    progress=None,
    records: list | None = None,
    benchmarks: list | None = None,
) -> tuple[dict, list[EnvironmentResult]]:
    """(meta of the model, one result per environment). ``progress(name)`` is called before
    each environment. An environment without evaluable queries is an error naming it. Given a
    list, ``records`` receives each environment's retrieval record (``clpr.run.retrieval``), and
    ``benchmarks`` the results of the environments' own benchmarks (Wild-Places, HeLiPR:
    ``clpr.eval.benchmark_runner``), from the same descriptors."""
    prepared = Path(prepared)
    index = read_index(prepared)
    names = list(envs) if envs else evaluable_environments(index)
    sets = {}
    for name in names:  # every set read and checked (unknown names too) before the model
        sets[name] = load_environment_eval_set(prepared, name, index)
        eval_set, _, path = sets[name]
        if eval_set.style == "multi_session" and eval_set.num_queries() == 0:
            raise ClprError(f"{path}: environment '{name}' has no query with a true match")
    recognizer = PlaceRecognizer.from_run(run_dir, step, device)
    results, described = [], []
    for name in names:
        eval_set, root, path = sets[name]
        if progress is not None:
            progress(name)
        embeddings = describe_runs(eval_set, root, recognizer.describe, batch)
        try:
            result, outcomes = score_with_outcomes(eval_set, embeddings)
        except ValueError as exc:  # e.g. a single-session sequence with no revisit
            raise ClprError(f"{path}: {exc}; nothing to evaluate") from None
        results.append(result)
        entry = index["environments"][name]
        if entry.get("benchmark"):
            described.append(Described(name, entry, eval_set, root, embeddings))
        if records is not None:
            from clpr.run.retrieval import record_from

            step_done = recognizer.meta["step"]
            records.append(record_from(eval_set, outcomes, root, result.recall_at_1, step_done))
    if benchmarks is not None:
        benchmarks.extend(benchmark_results(described))
    meta = {**recognizer.meta, "prepared": str(prepared.resolve())}
    return meta, results


def _null_nan(row: dict) -> dict:
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}


def results_json(meta: dict, results: list[EnvironmentResult], benchmarks=()) -> str:
    rows = [_null_nan(r.to_json()) for r in results]
    extra = {"benchmarks": [_null_nan(b.to_json()) for b in benchmarks]} if benchmarks else {}
    return json.dumps({**meta, "results": rows, **extra}, indent=1) + "\n"


def results_csv(results: list[EnvironmentResult]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf)
    fields = ["env", "style", "recall_at_1", "recall_at_1pct", "num_queries", "database_size"]
    writer.writerow(fields)
    for r in results:
        values = r.to_json()
        writer.writerow(["" if values[f] != values[f] else values[f] for f in fields])
    return buf.getvalue()
