# Paper Table II on the embedded benchmark with seeds, on the plateaued schedule: step 1 of 40
# epochs (where its recall levels off) and later steps of 60 (rate drop at 30), the length that
# sweeps/schedule-synth.yaml chose (docs/results.md, "Two schedules"). Joint training, the upper
# bound, learns every environment at once for 60 epochs (drop at 30): each environment gets at
# least as many epochs as in the continual protocol (40 for the first, 60 for the others). Rows in the order of the claims they
# decide, each row's three seeds before the next row (order: row): a sweep spread over sessions
# has the key claims with their seed spread first. Cells of one seed and loss kind share step 1,
# so seeds pair; paired differences are to KDF.
name: table2-plateau-synth
protocol: synth-4step
config: ../configs/synth-small-minkloc3d.yaml
# learning curves of each step's own environment every 5 epochs (they do not change training,
# so they are not part of a cell's definition): every cell shows whether its steps levelled off
# (5 points in a 60-epoch step's last third); schedule-synth's cells, curved every 2 epochs, are
# this sweep's seed-0 cells, and a cell begun with curves every 2 epochs continues with them
overrides: [eval.curve_every=5, eval.curve_environments=current, optim.epochs=60,
            "optim.milestones=[30]"]
methods:
  - {name: finetune, label: Fine-tuning}
  - {name: kdf, label: KDF}
  - {name: joint, protocol: synth-joint, label: Joint,
     overrides: [optim.initial_epochs=60, "optim.initial_milestones=[30]"]}
  - {name: lwf, label: LwF}
  - {name: ewc, label: EWC}
  - {name: incloud, label: InCloud}
  - {name: micl, label: MICL-T}
  - {name: ccl, label: CCL, group: contrastive}
  - {name: micl, params: {place: contrastive}, label: MICL-C, group: contrastive}
  - {name: kdf-c, label: KDF-C, group: contrastive}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0, 1, 2]
# plateau-step-ones: seed 0's step 1 as its records continued from it (trained
# by code before ebbc8cd, which rounds otherwise; sweeps/plateau-step-ones.sh makes it)
reuse_sweeps: [schedule-synth, table5-plateau-synth, plateau-step-ones]  # folders beside this one's: shared cells, step 1s
order: row
reference: KDF
tables: [methods, generalization, cost, environments]
description: >
  Table II on the embedded benchmark (`small`, synth-4step), MinkLoc3D, plateaued schedule
  (40 + 3 x 60 epochs, the later steps' length as schedule-synth chose it; joint training 60 epochs over every
  environment). Command:
  `clpr sweep sweeps/table2-plateau-synth.yaml --background --jobs 2`.
claims:
  - "F[KDF] <= 0.17 * F[Fine-tuning]"
  - "mR@1[KDF] >= mR@1[Joint] - 3"
  - "mR@1[KDF] >= mR@1[InCloud]"
  - "mR@1[KDF] >= mR@1[MICL-T]"
  - "mR@1[LwF] >= mR@1[Fine-tuning]"
  - "mR@1[EWC] >= mR@1[Fine-tuning]"
  - "mR@1[KDF-C] >= mR@1[CCL]"
  - "mR@1[KDF-C] >= mR@1[MICL-C]"
