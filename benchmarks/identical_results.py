"""Does a change keep training byte-identical? Trains the same short runs with the code of a base
commit and with the working tree (one thread each) and compares the weights of every step
checkpoint, the recall matrices, the metrics and every query's retrieval outcome.

    python benchmarks/identical_results.py --base HEAD~1 --prepared data/synth-small-prepared \\
        --protocol tests/protocols/tiny-2step.yaml

A refactor of the engine, the run folder or the evaluation should print ``identical`` for every
method; a change meant to alter training shows where it does.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
SHORT = ["optim.epochs=2", "batch.initial=8", "memory.pairs=8", "eval.batch=64",
         "backbone.params.voxel_size=0.03", "device=cpu"]  # fmt: skip
METHODS = {
    "kdf": ["method.name=kdf"],
    "ccl": ["method.name=ccl"],
    "micl-c": ["method.name=micl", "method.params.place=contrastive"],
    "kdf-c": ["method.name=kdf-c"],
    "finetune-curves": ["method.name=finetune", "eval.curve_every=1"],
    # a shared step 1 and a fusion twin ({name}: that run's folder, trained by the same code)
    "kdf-on-shared-step-1": ["method.name=kdf", "initial_from={finetune-curves}"],
    "kdf-without-fusion": ["method.name=kdf", "method.params={fusion: false}"],
    "kdf-fused-twin": ["method.name=kdf", "steps_from={kdf-without-fusion}"],
}
# The child checks that it imported the code it was given: run from the repository root, the
# interpreter's own path ('' first) would otherwise import the working tree for both.
TRAIN = ("import sys, torch, clpr; code = sys.argv.pop(1); "
         "assert clpr.__file__.startswith(code), (clpr.__file__, code); "
         "torch.set_num_threads(1); from clpr.cli import main; main()")  # fmt: skip
# Which earlier cell each cell of a sweep file takes its first steps from, and how many, in the
# words of either code: ``source`` / ``shared_steps``, or the older ``leader`` (step 1) and
# ``twin`` (every step). argv: the code, the sweep files' folder.
RELATIONS = """
import json, sys, tempfile
from pathlib import Path
code, folder = sys.argv[1:3]
import clpr
assert clpr.__file__.startswith(code), (clpr.__file__, code)
try:
    from clpr.results.spec import load_sweep
except ImportError:
    from clpr.sweep.spec import load_sweep
from clpr.sweep.cells import build_cells
out = {}
for path in sorted(Path(folder).glob("*.yaml")):
    try:
        spec = load_sweep(path)
    except Exception as exc:
        out[path.stem] = f"not read: {exc}"
        continue
    rows = []
    for c in build_cells(spec, Path(tempfile.mkdtemp()) / spec.name):
        if hasattr(c, "source"):
            source, n = c.source, c.shared_steps
        else:
            source = c.twin or c.leader
            n = c.total_steps if c.twin else int(c.leader is not None)
        rows.append([c.name, source.name if source else None, n])
    out[spec.name] = rows
print(json.dumps(out))
"""
# a sweep with a shared step 1 (KDF on fine-tuning's) and a fusion twin (KDF without fusion)
SWEEP_ROWS = [{"name": "finetune", "label": "FT"}, {"name": "kdf", "label": "KDF"},
              {"name": "kdf", "params": {"fusion": False}, "label": "KDF no fusion"}]  # fmt: skip


def train(code: Path, out: Path, args: list[str]) -> None:
    env = {**os.environ, "PYTHONPATH": str(code), "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    cmd = [sys.executable, "-c", TRAIN, str(code), "train", *args, "--out", str(out)]
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL, cwd=out.parent)


def differences(a: Path, b: Path) -> list[str]:
    found = []
    for step in sorted(p.name for p in (a / "checkpoints").glob("step_*.pt")):
        x = torch.load(a / "checkpoints" / step, weights_only=True)
        y = torch.load(b / "checkpoints" / step, weights_only=True)
        for part in ("model", "teacher"):
            if x.get(part) is not None and not all(torch.equal(x[part][k], y[part][k])
                                                   for k in x[part]):  # fmt: skip
                worst = max(float((x[part][k].double() - y[part][k].double()).abs().max())
                            for k in x[part] if x[part][k].is_floating_point())  # fmt: skip
                found.append(f"{step} {part} (max |weight difference| {worst:.2g})")
    for name in ("recall_matrix.json", "metrics.json"):
        if json.loads((a / name).read_text()) != json.loads((b / name).read_text()):
            found.append(name + _recall_difference(a / name, b / name))
    for record in sorted((a / "retrieval").rglob("*.npz")):
        x, y = np.load(record), np.load(b / record.relative_to(a))
        if not all(np.array_equal(x[k], y[k]) for k in ("query", "match", "truth", "outcome")):
            found.append(str(record.relative_to(a)))
    return found


def _recall_difference(a: Path, b: Path) -> str:
    """`` (max |Recall@1 difference| x)`` of two recall matrices, empty for other files."""
    x, y = json.loads(a.read_text()), json.loads(b.read_text())
    if not (isinstance(x, dict) and "recall_at_1" in x):
        return ""
    gap = np.nanmax(np.abs(np.array(x["recall_at_1"], float) - np.array(y["recall_at_1"], float)))
    return f" (max |Recall@1 difference| {gap:.2f})"


def sweep(code: Path, out: Path, prepared: Path, protocol: str) -> None:
    """The sweep of ``SWEEP_ROWS`` with ``code``, no ledger, no report: as sweep file keys where
    that code refuses the options (``RETIRED`` in its cli), else as the options it took."""
    import yaml

    new = "RETIRED" in (code / "clpr" / "cli.py").read_text()

    spec = {"name": "identity", "protocol": protocol, "prepared": str(prepared),
            "overrides": [o for o in SHORT if not o.startswith("device")],
            "methods": SWEEP_ROWS, "backbones": [{"name": "minkloc3d"}], "seeds": [0]}  # fmt: skip
    if new:
        spec.update(ledger=None, report=False)
    path = out.with_suffix(".yaml")
    path.write_text(yaml.safe_dump(spec))
    options = [] if new else ["--no-ledger", "--no-report"]
    env = {**os.environ, "PYTHONPATH": str(code), "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-c", TRAIN, str(code), "sweep", str(path), "--out", str(out),
           "--background", *options]  # fmt: skip
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL, cwd=out.parent)


def _runs_named(overrides: list[str], tmp: str, code: str) -> list[str]:
    """``{name}`` in an override: the folder of that earlier run trained by the same code."""
    out = []
    for o in overrides:
        for name in METHODS:
            o = o.replace("{" + name + "}", str(Path(tmp) / f"{name}-{code}"))
        out.append(o)
    return out


def relations(code: Path) -> dict:
    """Every shipped sweep file's cells and where each takes its first steps from, as ``code``
    builds them (the files are this tree's, read by both codes)."""
    env = {**os.environ, "PYTHONPATH": str(code)}
    cmd = [sys.executable, "-c", RELATIONS, str(code), str(ROOT / "sweeps")]
    done = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True, cwd=code)
    return json.loads(done.stdout)


def compare_relations(base: Path) -> None:
    theirs, ours = relations(base), relations(ROOT)
    for name in sorted(ours):
        same = theirs.get(name) == ours[name]
        cells = ours[name] if isinstance(ours[name], list) else []
        taking = sum(1 for _, source, _ in cells if source)
        what = "identical" if same else f"differs (base: {str(theirs.get(name))[:120]})"
        print(f"relations {name}: {len(cells)} cells, {taking} taking steps: {what}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", required=True, help="the commit to compare with")
    parser.add_argument("--prepared", type=Path, help="a prepared benchmark (not for --relations)")
    parser.add_argument("--protocol", default=str(ROOT / "tests/protocols/tiny-2step.yaml"))
    parser.add_argument("--sweep", action="store_true", help="also the sweep of SWEEP_ROWS")
    parser.add_argument("--only-sweep", action="store_true", help="the sweep alone")
    parser.add_argument("--relations", action="store_true",
                        help="only which cell each shipped sweep's cells take steps from")
    args = parser.parse_args()
    if args.prepared is None and not args.relations:
        parser.error("--prepared is needed to train")
    args.prepared = args.prepared.resolve() if args.prepared else None
    args.protocol = str(Path(args.protocol).resolve())
    with tempfile.TemporaryDirectory(prefix="clpr-identity-") as tmp:
        base = Path(tmp) / "base"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(base),
                        args.base], check=True, capture_output=True)  # fmt: skip
        try:
            if args.relations:
                return compare_relations(base)
            for name, extra in ({} if args.only_sweep else METHODS).items():
                common = ["--protocol", args.protocol, "--prepared", str(args.prepared), *SHORT]
                train(base, Path(tmp) / f"{name}-base", common + _runs_named(extra, tmp, "base"))
                train(ROOT, Path(tmp) / f"{name}-new", common + _runs_named(extra, tmp, "new"))
                found = differences(Path(tmp) / f"{name}-base", Path(tmp) / f"{name}-new")
                print(f"{name}: " + ("identical" if not found else "differs: " + ", ".join(found)))
            if args.sweep or args.only_sweep:
                # each code's sweep in its own parent folder: the store of trained steps beside
                # a sweep folder would otherwise hand the base's steps to the new code
                ours, theirs = Path(tmp) / "new" / "identity", Path(tmp) / "old" / "identity"
                for code, out in ((base, theirs), (ROOT, ours)):
                    out.parent.mkdir()
                    sweep(code, out, args.prepared, args.protocol)
                for cell in sorted(theirs.glob("minkloc3d/*/seed0")):
                    other = ours / cell.relative_to(theirs)
                    found = differences(cell, other)
                    print(f"sweep {cell.parent.name}: "
                          + ("identical" if not found else "differs: " + ", ".join(found)))
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)],
                           check=False, capture_output=True)  # fmt: skip


if __name__ == "__main__":
    main()
