# Does L_RKD help once its soft rank is less sharp? Base + RKD (KDF without DKD and fusion) at
# τ 0.01 (the Table V row), 0.05 and 0.1 beside Base, on the plateaued schedule, seeds 0 and 1.
# It reuses table5-plateau-synth's runs: Base and the τ 0.01 row are Table V's
# cells, and every cell starts from Table II's step 1 of its seed.
name: rkd-tau-plateau-synth
protocol: synth-4step
config: ../configs/synth-small-minkloc3d.yaml
overrides: [eval.curve_every=5, eval.curve_environments=current, optim.epochs=60,
            "optim.milestones=[30]"]
methods:
  - {name: finetune, params: {replay: true}, label: Base}
  - {name: kdf, params: {dkd: false, fusion: false}, label: "Base + RKD"}
  - {name: kdf, params: {dkd: false, fusion: false, tau: 0.05}, label: "Base + RKD, τ 0.05"}
  - {name: kdf, params: {dkd: false, fusion: false, tau: 0.1}, label: "Base + RKD, τ 0.1"}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0, 1]
# plateau-step-ones: seed 0's step 1 as its records continued from it (trained
# by code before ebbc8cd, which rounds otherwise; sweeps/plateau-step-ones.sh makes it)
reuse_sweeps: [table5-plateau-synth, plateau-step-ones]  # folders beside this one's: shared cells, step 1s
order: row  # each row's seeds before the next row
reference: Base
tables: [methods, cost]
description: >
  L_RKD's soft-rank temperature on the plateaued schedule (the hypothesis for
  `mR@1[Base + RKD] >= mR@1[Base]`). Command: `clpr sweep sweeps/rkd-tau-plateau-synth.yaml
  --background --jobs 2`.
claims:
  - "mR@1[Base + RKD, τ 0.05] >= mR@1[Base]"
  - "mR@1[Base + RKD, τ 0.1] >= mR@1[Base]"
