# Is EWC only as good as fine-tuning because its weight is too small? EWC at λ = 100 (the
# Table II row), 1000 and 10000 beside fine-tuning, on the plateaued schedule, seeds 0 and 1.
# It reuses table2-plateau-synth's runs: the λ = 100 and fine-tuning cells are
# Table II's, every cell starts from Table II's step 1 of its seed.
name: ewc-weight-plateau-synth
protocol: synth-4step
config: ../configs/synth-small-minkloc3d.yaml
overrides: [eval.curve_every=5, eval.curve_environments=current, optim.epochs=60,
            "optim.milestones=[30]"]
methods:
  - {name: finetune, label: Fine-tuning}
  - {name: ewc, label: EWC}
  - {name: ewc, params: {weight: 1000.0}, label: "EWC, λ 1000"}
  - {name: ewc, params: {weight: 10000.0}, label: "EWC, λ 10000"}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0, 1]
# plateau-step-ones: seed 0's step 1 as its records continued from it (trained
# by code before ebbc8cd, which rounds otherwise; sweeps/plateau-step-ones.sh makes it)
reuse_sweeps: [table2-plateau-synth, plateau-step-ones]  # folders beside this one's: shared cells, step 1s
order: row  # each row's seeds before the next row
reference: Fine-tuning
tables: [methods, cost]
description: >
  EWC's weight λ on the plateaued schedule (the hypothesis for `mR@1[EWC] >= mR@1[Fine-tuning]`).
  Command: `clpr sweep sweeps/ewc-weight-plateau-synth.yaml --background --jobs 2`.
claims:
  - "mR@1[EWC, λ 1000] >= mR@1[Fine-tuning]"
  - "mR@1[EWC, λ 10000] >= mR@1[Fine-tuning]"
