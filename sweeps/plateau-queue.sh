#!/usr/bin/env bash
# The plateaued evidence of docs/results.md as two background queues of sweeps, one torch thread
# each (`--background`: nice 19), for a 2-core machine beside other work. Resumable: run it again
# in a new session and each sweep continues where it stopped, skipping the cells the ledger
# (results/) records; a sweep that fails stops its queue (its log says why). Each queue runs from
# its own worktree of HEAD, so editing this checkout while they run (for hours) changes nothing
# under them. Records land in results/ as cells finish; commit them with
# `clpr results results --docs docs/results.md`.
#   sweeps/plateau-queue.sh            start both queues (logs: runs/queues/<queue>.log)
#   sweeps/plateau-queue.sh --status   each queue's sweep and last lines
set -euo pipefail
QUEUES=${QUEUES:-runs/queues}
PREPARED=${PREPARED:-data/synth-small-prepared}
CLPR=${CLPR:-.venv/bin/clpr}
# What is left, in two queues of about equal hours. Every triplet cell of seeds 0 and 2 is
# recorded, so their recorded step 1s are not made again (STEP_ONES=1 runs
# sweeps/plateau-step-ones.sh first, for a row added later). Seed 1's Table II cells run in queue
# B in a folder of their own (one sweep process per folder), training seed 1's step 1 there;
# queue A's Table V seed 1 takes that step 1 and KDF's cell from it (a sweep copies the record of
# a cell another sweep recorded, or reuses the finished run folder). kdf-c-batches-plateau-synth
# (the test of the failing KDF-C >= CCL, >= MICL-C) runs seed 0 in queue A, after KDF-C's seed 2,
# and seed 1 in queue B in a folder of its own, after the seed-1 CCL and MICL-C cells it copies
# and whose step 1 it starts from. Table IV (table4-plateau-synth, "if the CPU allows") follows
# in queue A on seeds 1 and 2, and in queue B on seed 0 (in a folder of its own), after seed 0's
# recorded step 1 ("step-ones 0": sweeps/plateau-step-ones.sh for that seed).
# Then the beyond-KDF rows (beyond-kdf-plateau-synth), the last sweep: queue A runs it with two
# worker processes once queue B has nothing left (queue B's sweeps are all recorded).
# Two queues on 2 cores, not more: beside them, a third one-thread cell (TransLoc3D's step 1)
# slowed MICL-T's later-step epochs from about 62 to 105 s and Base + RKD's from 39 to 60 s, and
# its own first epoch took 1709 s against the 918 s of its record (9177 s for 10 epochs; AMD EPYC,
# AVX2, 2026-12-22).
SEED1=runs/sweeps/table2-plateau-synth-seed1
QUEUE_A=("table2-plateau-synth --seed 0 --seed 2" "kdf-c-batches-plateau-synth --seed 0"
         "table5-plateau-synth --seed 1 --reuse-from $SEED1"
         "table4-plateau-synth --seed 1 --reuse-from $SEED1" "table4-plateau-synth --seed 2"
         "beyond-kdf-plateau-synth --jobs 2 --reuse-from $SEED1")
QUEUE_B=("table2-plateau-synth --seed 1 --out $SEED1"
         "kdf-c-batches-plateau-synth --seed 1 --out runs/sweeps/kdf-c-batches-plateau-synth-seed1 --reuse-from $SEED1"
         "table2-seeds-transloc3d" "step-ones 0"
         "table4-plateau-synth --seed 0 --out runs/sweeps/table4-plateau-synth-seed0")

alive() { [ -f "$QUEUES/$1.pid" ] && kill -0 "$(cat "$QUEUES/$1.pid")" 2>/dev/null; }

if [ "${1:-}" = "--status" ]; then
  for q in A B; do
    state=stopped; alive $q && state="running (pid $(cat "$QUEUES/$q.pid"))"
    echo "queue $q: $state"
    [ -f "$QUEUES/$q.log" ] || continue
    line=$(grep -E "^\[queue\] $q: clpr sweep " "$QUEUES/$q.log" | tail -n 1)
    sweep=$(echo "$line" | awk '{print $5}')
    folder=$(echo "$line" | grep -oE -- "--out [^ ]+" | cut -d" " -f2 || true)
    cell=$(grep -E ": running$" "$QUEUES/$q.log" | tail -n 1 | sed 's/^\[sweep\] //; s/: running$//')
    echo "  sweep $sweep, cell $cell"
    scalars=${folder:-runs/sweeps/$sweep}/$cell/scalars.csv
    [ -f "$scalars" ] && echo "  at step, epoch $(tail -n 1 "$scalars" | cut -d, -f1,2)"
  done
  exit 0
fi

[ -x "$CLPR" ] || { echo "$CLPR: not installed; run make install" >&2; exit 1; }
if [ ! -d "$PREPARED" ]; then  # the embedded benchmark, as make demo makes it
  "$CLPR" synth --preset small --out data/synth-small
  "$CLPR" prepare synth data/synth-small --out "$PREPARED" --reuse
fi
if [ "${STEP_ONES:-0}" = 1 ]; then  # seeds 0 and 2's recorded step 1s ("there already" when they are)
  sweeps/plateau-step-ones.sh
fi
mkdir -p "$QUEUES"

run_queue() {  # name, sweeps...
  local name=$1 tree=$QUEUES/tree-$1; shift
  for sweep in "$@"; do
    if [ "${sweep%% *}" = step-ones ]; then  # recorded step 1s the next sweeps reuse
      echo "[queue] $name: $sweep ($(date -u +%FT%TZ))"
      SEEDS=${sweep#step-ones } "$tree/sweeps/plateau-step-ones.sh" \
        || { echo "[queue] $name: stopped, $sweep failed"; return 1; }
      continue
    fi
    echo "[queue] $name: clpr sweep $sweep ($(date -u +%FT%TZ))"
    # a folder to reuse from that a fresh machine lacks (its cells recorded): nothing to reuse
    for dir in $(echo "$sweep" | grep -oE -- "--reuse-from [^ ]+" | cut -d" " -f2); do
      mkdir -p "$dir"
    done
    # shellcheck disable=SC2086  # the sweep's name and its seed options
    # (the entry's options last: an entry's --jobs 2 wins, for a queue that has both cores)
    PYTHONPATH=$tree nice "$CLPR" sweep "$tree/sweeps/${sweep%% *}.yaml" \
      --background --jobs 1 --prepared "$PREPARED" ${sweep#"${sweep%% *}"} \
      || { echo "[queue] $name: stopped, $sweep failed"; return 1; }
  done
  echo "[queue] $name: every sweep done"
}

for q in A B; do
  if alive $q; then echo "queue $q: running already (pid $(cat "$QUEUES/$q.pid"))"; continue; fi
  tree=$QUEUES/tree-$q
  git worktree remove --force "$tree" 2>/dev/null || true
  git worktree prune
  git worktree add -q --detach "$tree" HEAD
  if [ $q = A ]; then sweeps=("${QUEUE_A[@]}"); else sweeps=("${QUEUE_B[@]}"); fi
  export CLPR PREPARED QUEUES
  nohup bash -c "$(declare -f run_queue); run_queue $q $(printf '%q ' "${sweeps[@]}")" \
    >> "$QUEUES/$q.log" 2>&1 &
  echo $! > "$QUEUES/$q.pid"
  echo "queue $q: started (pid $!, log $QUEUES/$q.log): ${sweeps[*]}"
done
