"""Where am I? A finished run as a place recogniser, in a few lines of Python.

Builds a place database from one prepared environment's first test run (its scans and their
positions), then localises the scans of another run of it against that map and prints how
many land within the environment's test radius:

    python examples/recognize.py runs/kdf --prepared data/synth-small-prepared --env urban
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from clpr.data.artifacts import load_environment_eval_set
from clpr.place import PlaceRecognizer


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a finished run folder")
    parser.add_argument("--prepared", type=Path, required=True)
    parser.add_argument("--env", required=True, help="an environment with two test runs or more")
    parser.add_argument("--queries", type=int, default=20)
    args = parser.parse_args()

    eval_set, root, _ = load_environment_eval_set(args.prepared, args.env)
    map_run, query_run = eval_set.runs[0], eval_set.runs[1]
    recognizer = PlaceRecognizer.from_run(args.run)  # the model after its last step
    recognizer.build_database([root / p for p in map_run.rel_paths], map_run.positions)

    near = 0
    for path, truth in list(zip(query_run.rel_paths, query_run.positions))[: args.queries]:
        best = recognizer.query(root / path, k=1)[0]  # the nearest place in descriptor space
        near += bool(np.linalg.norm(np.asarray(best.position) - truth) < eval_set.thresholds.test_m)
    print(f"{near} of {min(args.queries, len(query_run))} queries localised within "
          f"{eval_set.thresholds.test_m:g} m of their true position")


if __name__ == "__main__":
    main()
