# Paper Table V on the embedded benchmark with seeds: L_RKD, L_DKD and knowledge
# fusion added to "Base" (the place loss with the replay memory, paper-notes 9), on the plateaued
# schedule of sweeps/table2-plateau-synth.yaml, whose runs (and schedule-synth's) it reuses:
# the KDF row is Table II's KDF and every cell starts from Table II's step 1 of its seed. Rows
# in the order of the claims they decide (L_RKD's two first, the paper's novelty), each row's
# three seeds before the next row: a sweep spread over sessions has those claims with their
# seed spread before the other ablation rows. A row with fusion trains exactly as the row
# without it (fusion only changes the retrieval descriptor: the demo Table V's four such pairs
# ended step 4 with bit-identical weights on every seed, experiments/fusion_twins.py): each
# row without fusion comes before its fused twin, whose cells take its steps (`steps_from`)
# and only evaluate them.
name: table5-plateau-synth
protocol: synth-4step
config: ../configs/synth-small-minkloc3d.yaml
# learning curves of each step's own environment every 5 epochs (they do not change training,
# so they are not part of a cell's definition): every cell shows whether its steps levelled off
# (5 points in a 60-epoch step's last third); schedule-synth's cells, curved every 2 epochs, are
# this sweep's seed-0 cells, and a cell begun with curves every 2 epochs continues with them
overrides: [eval.curve_every=5, eval.curve_environments=current, optim.epochs=60,
            "optim.milestones=[30]"]
methods:
  - {name: finetune, params: {replay: true}, label: Base}
  - {name: kdf, params: {dkd: false, fusion: false}, label: Base + RKD}
  - {name: kdf, label: Base + RKD + DKD + fusion (KDF)}
  - {name: kdf, params: {rkd: false, fusion: false}, label: Base + DKD}
  - {name: kdf, params: {rkd: false}, label: Base + DKD + fusion}
  - {name: kdf, params: {fusion: false}, label: Base + RKD + DKD}
  - {name: kdf, params: {rkd: false, dkd: false}, label: Base + fusion}
  - {name: kdf, params: {dkd: false}, label: Base + RKD + fusion}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0, 1, 2]
# plateau-step-ones: seed 0's step 1 as its records continued from it (trained
# by code before ebbc8cd, which rounds otherwise; sweeps/plateau-step-ones.sh makes it)
reuse_sweeps: [schedule-synth, table2-plateau-synth, plateau-step-ones]  # folders beside this one's: shared cells, step 1s
order: row  # each row's seeds before the next row
reference: Base + RKD + DKD + fusion (KDF)
tables: [methods, cost, environments]
description: >
  Table V (ablation of KDF's parts) on the plateaued schedule of table2-plateau-synth. Command:
  `clpr sweep sweeps/table5-plateau-synth.yaml --background --jobs 2`.
claims:
  - "mR@1[Base + RKD] >= mR@1[Base]"
  - "mR@1[Base + DKD] >= mR@1[Base]"
  - "mR@1[Base + RKD + DKD + fusion (KDF)] >= mR@1[Base + DKD + fusion]"
  - "mR@1[Base + RKD + DKD + fusion (KDF)] >= mR@1[Base]"
  # the test of "fusion absorbs L_RKD's gain" (docs/results.md): L_RKD beside L_DKD, unfused
  - "mR@1[Base + RKD + DKD] >= mR@1[Base + DKD]"
