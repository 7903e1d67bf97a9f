#!/usr/bin/env bash
# The recorded MinkLoc3D step 1s of the plateaued sweeps' seeds 0 and 2 (docs/results.md, "The
# plateaued sweeps' step 1s"), in runs/sweeps/plateau-step-ones, which the plateaued sweeps
# reuse (`reuse_sweeps`); both at once, one torch thread each, so that the two queues of
# sweeps/plateau-queue.sh start with them and neither trains one the other needs too.
# * seed 0 (ce372ae2b026) was trained before commit ebbc8cd (the 5^3 single-channel stem
#   convolution as one matmul over gathered columns), which rounds otherwise: today's code
#   trains other weights from the same seed (91dba2c56888); commit 142e777 (ebbc8cd's parent)
#   trains it again bit for bit.
# * seed 2 (2cb2b4339b0a): today's code trains it again bit for bit.
# A seed whose step 1 a plateaued fine-tuning cell folder holds already is not trained again.
# Run from the repository root on a machine whose runs/ came back without them (~20 min):
#   sweeps/plateau-step-ones.sh            (SEEDS=0: only seed 0's)
set -euo pipefail
OLD=142e777
OUT=${OUT:-runs/sweeps/plateau-step-ones/minkloc3d/fine-tuning}
root=$(pwd)
abs() { case $1 in /*) echo "$1" ;; *) echo "$root/$1" ;; esac; }
OUT=$(abs "$OUT")
PYTHON=$(abs "${PYTHON:-.venv/bin/python}")
declare -A WANT=([0]=ce372ae2b026 [2]=2cb2b4339b0a)
declare -A CODE=([0]=$OLD [2]=HEAD)
trees=()
trap 'for t in "${trees[@]}"; do git worktree remove --force "$t"; done' EXIT

config_of() {  # seed: the plateaued fine-tuning cell's config, as the checked-out code reads it
  # (no `steps_from` before ebbc8cd)
  PYTHONPATH=. "$PYTHON" - "$1" "$root" <<'PY'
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
}

step_one() {  # seed, tree: trains it there until step 1's checkpoint is written, checks it
  local seed=$1 tree=$2 folder=$OUT/seed$1 config pid got
  config=$(mktemp /tmp/clpr-step-one-XXXX.yaml)
  (cd "$tree" && config_of "$seed") > "$config"
  mkdir -p "$(dirname "$folder")"
  # 142e777 has no --until-step: stopped once step 1's checkpoint is written; run inside the
  # tree: `python -m` puts the working folder before PYTHONPATH
  (cd "$tree" && OMP_NUM_THREADS=1 PYTHONPATH="$tree" exec nice "$PYTHON" -m clpr.cli \
    train --config "$config" --protocol synth-4step --prepared "$root/data/synth-small-prepared" \
    --out "$folder" > /dev/null) &
  pid=$!
  until [ -f "$folder/checkpoints/step_1.pt" ]; do
    kill -0 $pid 2>/dev/null || { echo "seed $seed: training stopped before step 1" >&2; return 1; }
    sleep 5
  done
  sleep 5; kill $pid; wait $pid 2>/dev/null || true
  got=$(PYTHONPATH=. "$PYTHON" -c "
import sys; from pathlib import Path
from clpr.run.checkpoint import read_step, weights_sha256
print(weights_sha256(read_step(Path(sys.argv[1])).model)[:12])" "$folder/checkpoints/step_1.pt")
  if [ "$got" != "${WANT[$seed]}" ]; then
    echo "seed $seed: step 1 $got, not the recorded ${WANT[$seed]}" >&2; return 1
  fi
  echo "seed $seed: step 1 $got, as recorded"
}

jobs=()
for seed in ${SEEDS:-${!WANT[@]}}; do
  [ -n "${WANT[$seed]:-}" ] || { echo "seed $seed: no recorded plateaued step 1" >&2; exit 1; }
  folder=$OUT/seed$seed
  there=$(ls runs/sweeps/{plateau-step-ones,table2-plateau-synth}/minkloc3d/fine-tuning/seed$seed/checkpoints/step_1.pt 2>/dev/null | head -n 1 || true)
  if [ -n "$there" ]; then echo "seed $seed: there already ($there)"; continue; fi
  [ -e "$folder" ] && { echo "$folder: exists without a step 1; move it away first" >&2; exit 1; }
  tree=$(mktemp -d "/tmp/clpr-${CODE[$seed]}-XXXX")
  git worktree add -q --detach "$tree" "${CODE[$seed]}"
  trees+=("$tree")
  step_one "$seed" "$tree" & jobs+=($!)
done
failed=0
for job in "${jobs[@]}"; do wait "$job" || failed=1; done
exit $failed
