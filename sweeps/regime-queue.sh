#!/usr/bin/env bash
# The regime's tables (docs/results.md) as one background queue for a 2-core machine: each sweep
# with two one-thread workers (`--background --jobs 2`: nice 19), from a git worktree pinned at
# HEAD, so that editing this checkout while it runs (for hours) changes nothing under it.
# Resumable: run it again in a new session and each sweep continues where it stopped, skipping
# the cells the ledger (results/) records; a sweep that fails stops the queue (its log says why).
# Records land in results/ as cells finish; commit them with
# `clpr results results --docs docs/results.md`. Check `lscpu` first: a table's cells pair only
# within one machine. A table begun on another machine is finished here from this machine's own
# step 1s (`--rerun-elsewhere`: its cells recorded elsewhere train again, the earlier records
# kept and shown; those recorded here stay, so the queue resumes). Tables II and IV are finished
# (AMD EPYC, AVX-512 and AVX2-only): they are not in the queue.
#   sweeps/regime-queue.sh            start the queue (log: runs/queues/regime.log)
#   sweeps/regime-queue.sh --status   its sweep and last lines
set -euo pipefail
QUEUES=${QUEUES:-runs/queues}
PREPARED=${PREPARED:-data/synth-regime-prepared}
CLPR=${CLPR:-.venv/bin/clpr}
TREE=$QUEUES/tree-regime
# The two KDF-C tests first: on the AVX-512 machine Table II's contrastive step 1s are in its
# store of trained steps, so each costs its three new cells; then the longer contrastive step 1.
SWEEPS=("regime-contrastive-step-one-synth" "kdf-c-batches-regime-synth"
        "kdf-c-weight-regime-synth" "regime-contrastive-step-one-long-synth"
        "table5-regime-synth --rerun-elsewhere"
        "kdf-memory-size-regime-synth" "ewc-weight-regime-synth" "table4-dkd-weight-regime-synth")
# Then (THEN=1): every backbone through the protocol (hours of CPU each: docs/benchmarks.md).
if [ "${THEN:-0}" = 1 ]; then
  SWEEPS+=("backbones-regime-synth")
fi

if [ "${1:-}" = "--status" ]; then
  state=stopped
  [ -f "$QUEUES/regime.pid" ] && kill -0 "$(cat "$QUEUES/regime.pid")" 2>/dev/null \
    && state="running (pid $(cat "$QUEUES/regime.pid"))"
  echo "queue: $state"
  [ -f "$QUEUES/regime.log" ] && grep -E "^\[queue\]|done, " "$QUEUES/regime.log" | tail -n 3
  exit 0
fi
[ -x "$CLPR" ] || { echo "$CLPR: not installed; run make install" >&2; exit 1; }
if [ ! -d "$PREPARED" ]; then  # the regime's benchmark, as configs/regime.yaml says
  "$CLPR" synth --preset regime --out data/synth-regime
  "$CLPR" prepare synth data/synth-regime --out "$PREPARED" --reuse
fi
mkdir -p "$QUEUES"
git worktree remove --force "$TREE" 2>/dev/null || true
git worktree prune
git worktree add -q --detach "$TREE" HEAD
run_queue() {
  for sweep in "$@"; do
    echo "[queue] clpr sweep $sweep ($(date -u +%FT%TZ))"
    # shellcheck disable=SC2086  # the sweep's name and its options
    PYTHONPATH=$TREE nice "$CLPR" sweep "$TREE/sweeps/${sweep%% *}.yaml" --background --jobs 2 \
      --prepared "$PREPARED" ${sweep#"${sweep%% *}"} \
      || { echo "[queue] stopped, $sweep failed"; return 1; }
  done
  echo "[queue] every sweep done ($(date -u +%FT%TZ))"
}
export CLPR PREPARED TREE
nohup bash -c "$(declare -f run_queue); run_queue $(printf '%q ' "${SWEEPS[@]}")" \
  >> "$QUEUES/regime.log" 2>&1 &
echo $! > "$QUEUES/regime.pid"
echo "queue started (pid $!, log $QUEUES/regime.log): ${SWEEPS[*]}"
