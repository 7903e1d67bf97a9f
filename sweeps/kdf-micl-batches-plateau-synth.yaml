# Does MICL-T end above KDF on the plateaued Table II because of its batches, not its loss?
# MICL's code draws half of every batch's pairs from the replay memory and makes an epoch one
# pass over the new data (`memory_share` 0.5: about 1.5 times the batches of an epoch under
# InCloud's rule); KDF keeps InCloud's rule (memory items are ordinary items of the step's data,
# an epoch one pass over both). On
# `small` the 64 stored pairs are a third of urban's 361 training scans after step 1 (Oxford's
# 256 pairs: about 2 % of its 21.7 k), so a heavy replay dose is close to training on the old
# environments again: MICL-T's urban ends above its own step 1 (69.8 and 66.5 against 63.7
# and 61.5, seeds 0 and 2) and its suburb step levels off (73.1 and 74.5, where KDF's ends at
# 65.7 and 63.5 still rising). KDF with MICL's batches, and its unfused twin (which takes its
# steps), seeds 0 and 1; each cell starts from Table II's step 1 of its seed (the share is
# chosen after step 1). MICL-T's cells are Table II's: the sweep copies their records.
name: kdf-micl-batches-plateau-synth
protocol: synth-4step
config: ../configs/synth-small-minkloc3d.yaml
overrides: [eval.curve_every=5, eval.curve_environments=current, optim.epochs=60,
            "optim.milestones=[30]"]
methods:
  - {name: kdf, params: {fusion: false}, overrides: [memory.share=0.5],
     label: "Base + RKD + DKD, share 0.5"}
  - {name: kdf, overrides: [memory.share=0.5], label: "KDF, share 0.5"}
  - {name: micl, label: MICL-T}  # Table II's cells (their records are copied)
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0, 1]
# plateau-step-ones: seed 0's step 1 as its records continued from it (trained
# by code before ebbc8cd, which rounds otherwise; sweeps/plateau-step-ones.sh makes it);
# kdf-memory-share-plateau-synth: seed 1's
reuse_sweeps: [table2-plateau-synth, plateau-step-ones, kdf-memory-share-plateau-synth]
order: seed  # a seed's rows before the next seed: each seed answers the test as it finishes
reference: "KDF, share 0.5"
tables: [methods, cost, environments]
claims:
  - "mR@1[KDF, share 0.5] >= mR@1[MICL-T]"
  - "mR@1[Base + RKD + DKD, share 0.5] >= mR@1[MICL-T]"
description: >
  KDF with MICL's batch composition (half of every batch's pairs from the replay memory, an
  epoch one pass over the new data), the hypothesis for the failing
  `mR@1[KDF] >= mR@1[MICL-T]` of the plateaued Table II. Command:
  `clpr sweep sweeps/kdf-micl-batches-plateau-synth.yaml --background --jobs 2`.
