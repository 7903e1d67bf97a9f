# Does KDF-C end below CCL and MICL-C on the plateaued Table II because of its batches? CCL's and
# MICL's code draw half of every batch's pairs from the replay memory and make an epoch one pass
# over the new data (`memory_share` 0.5); KDF-C keeps KDF's rule (InCloud's: memory items are
# ordinary items of the step's data). On `small` the 64 stored pairs are a third of urban's 361
# training scans, so that dose retrains urban past its step 1: after a contrastive step 1 that
# ends urban at 42.2 (seed 0), CCL ends it at 58.0 and MICL-C at 66.3, where KDF's distillation
# holds the student to its step-1 teacher. The same test moved KDF from 81.17 to 84.79 mR@1 on
# seed 0 (kdf-micl-batches-plateau-synth). KDF-C with those batches, and its unfused twin (which
# takes its steps), seeds 0 and 1, each from Table II's contrastive step 1 of its seed; CCL's and
# MICL-C's cells are Table II's (the sweep copies their records). Seed 1's step 1 and rows live
# in Table II's seed-1 folder: run it with `--seed 1 --reuse-from
# runs/sweeps/table2-plateau-synth-seed1` once that folder has CCL and MICL-C.
name: kdf-c-batches-plateau-synth
protocol: synth-4step
config: ../configs/synth-small-minkloc3d.yaml
overrides: [eval.curve_every=5, eval.curve_environments=current, optim.epochs=60,
            "optim.milestones=[30]"]
methods:
  - {name: kdf-c, params: {fusion: false}, overrides: [memory.share=0.5], group: contrastive,
     label: "KDF-C without fusion, share 0.5"}
  - {name: kdf-c, overrides: [memory.share=0.5], group: contrastive, label: "KDF-C, share 0.5"}
  - {name: ccl, label: CCL, group: contrastive}  # Table II's cells (their records are copied)
  - {name: micl, params: {place: contrastive}, label: MICL-C, group: contrastive}  # likewise
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0, 1]
reuse_sweeps: [table2-plateau-synth]  # the contrastive step 1s, CCL's and MICL-C's cells
order: seed  # a seed's rows before the next seed: each seed answers the test as it finishes
reference: "KDF-C, share 0.5"
tables: [methods, cost, environments]
claims:
  - "mR@1[KDF-C, share 0.5] >= mR@1[CCL]"
  - "mR@1[KDF-C, share 0.5] >= mR@1[MICL-C]"
  - "mR@1[KDF-C without fusion, share 0.5] >= mR@1[CCL]"
description: >
  KDF-C with CCL's and MICL's batch composition (half of every batch's pairs from the replay
  memory, an epoch one pass over the new data), the hypothesis for the failing
  `mR@1[KDF-C] >= mR@1[CCL]` and `>= mR@1[MICL-C]` of the plateaued Table II. Command:
  `clpr sweep sweeps/kdf-c-batches-plateau-synth.yaml --seed 0 --background`.
