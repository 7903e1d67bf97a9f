#!/usr/bin/env bash
# Seed 0's MinkLoc3D step 1 of the plateaued sweeps, as its records continued from it
# (ce372ae2b026). It was trained before commit ebbc8cd (the 5^3 single-channel stem convolution
# as one matmul over gathered columns), which rounds otherwise: today's code trains other
# weights from the same seed (91dba2c56888), with which no recorded seed-0 cell pairs. Commit
# 142e777 (ebbc8cd's parent) trains it again bit for bit; the plateaued sweeps take it from
# runs/sweeps/plateau-step-ones (`reuse_sweeps`). Run from the repository root on a machine whose
# runs/ came back without it (one torch thread, ~10 min):
#   sweeps/plateau-step-ones.sh
set -euo pipefail
OLD=142e777
OUT=${OUT:-runs/sweeps/plateau-step-ones/minkloc3d/fine-tuning}
root=$(pwd)
abs() { case $1 in /*) echo "$1" ;; *) echo "$root/$1" ;; esac; }
OUT=$(abs "$OUT")
PYTHON=$(abs "${PYTHON:-.venv/bin/python}")
declare -A WANT=([0]=ce372ae2b026)
tree=$(mktemp -d /tmp/clpr-$OLD-XXXX)
git worktree add -q --detach "$tree" "$OLD"
trap 'git worktree remove --force "$tree"' EXIT
for seed in "${!WANT[@]}"; do
  folder=$OUT/seed$seed
  if [ -f "$folder/checkpoints/step_1.pt" ]; then echo "$folder: there already"; continue; fi
  [ -e "$folder" ] && { echo "$folder: exists without a step 1; move it away first" >&2; exit 1; }
  config=$(mktemp /tmp/clpr-step-one-XXXX.yaml)
  # the plateaued fine-tuning cell's config, from its sweep file, as that commit reads it (no
  # `steps_from` then)
  PYTHONPATH=. "$PYTHON" - "$seed" "$root" > "$config" <<'PY'
import sys, yaml
from pathlib import Path
from clpr.sweep.cells import build_cells
from clpr.sweep.spec import load_sweep
spec = load_sweep("sweeps/table2-plateau-synth.yaml")
spec.prepared = f"{sys.argv[2]}/data/synth-small-prepared"
cell = next(c for c in build_cells(spec, Path("runs/sweeps") / spec.name)
            if c.method.name == "finetune" and c.seed == int(sys.argv[1]))
data = cell.config.model_dump(mode="json")
data.pop("steps_from", None)
print(yaml.safe_dump(data, sort_keys=False))
PY
  mkdir -p "$(dirname "$folder")"
  # that commit has no --until-step: stopped once step 1's checkpoint is written
  # run inside the old tree: `python -m` puts the working folder before PYTHONPATH
  (cd "$tree" && OMP_NUM_THREADS=1 PYTHONPATH="$tree" exec nice "$PYTHON" -m clpr.cli \
    train --config "$config" --protocol synth-4step --prepared "$root/data/synth-small-prepared" \
    --out "$folder") &
  pid=$!
  until [ -f "$folder/checkpoints/step_1.pt" ]; do
    kill -0 $pid 2>/dev/null || { echo "seed $seed: training stopped before step 1" >&2; exit 1; }
    sleep 5
  done
  sleep 5; kill $pid; wait $pid 2>/dev/null || true
  got=$(PYTHONPATH=. "$PYTHON" -c "
import sys; from pathlib import Path
from clpr.run.checkpoint import read_step, weights_sha256
print(weights_sha256(read_step(Path(sys.argv[1])).model)[:12])" "$folder/checkpoints/step_1.pt")
  if [ "$got" != "${WANT[$seed]}" ]; then
    echo "seed $seed: step 1 $got, not the recorded ${WANT[$seed]}" >&2; exit 1
  fi
  echo "seed $seed: step 1 $got, as recorded"
done
