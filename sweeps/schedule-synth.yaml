# The later steps' length, from evidence (the plateaued schedule of the paper's Tables II and V
# on the embedded benchmark): fine-tuning and KDF, seed 0, step 1 of 40 epochs (its plateau,
# docs/benchmarks.md), later steps of 12 (rate drop at 6), 24 (drop at 12), 36 (drop at 18) or 60 (drop at 30) epochs, learning
# curves every 2 epochs of the step's own environment. The rule: the shortest length after
# which every later step's own environment gains <= 1 point of Recall@1 over its last third
# (read from learning_curve.csv of each cell; `clpr report` draws them).
name: schedule-synth
protocol: synth-4step
config: ../configs/synth-small-minkloc3d.yaml
overrides:
  - eval.curve_every=2
  - eval.curve_environments=current
# Fine-tuning first at each length: a length that fails for it fails the rule, and its KDF cell
# is not needed. 12 failed (suburb +5.2), so KDF has no 12-epoch cell; 24 failed (campus +1.2)
# while KDF levelled off; 36 failed (riverside +1.1, suburb +1.6, and suburb was still rising
# fast at the rate drop), so fine-tuning measures the paper's 60 (drop at 30).
methods:
  - {name: finetune, label: "Fine-tuning, 12"}
  - {name: finetune, overrides: [optim.epochs=24, "optim.milestones=[12]"], label: "Fine-tuning, 24"}
  - {name: kdf, overrides: [optim.epochs=24, "optim.milestones=[12]"], label: "KDF, 24"}
  - {name: finetune, overrides: [optim.epochs=36, "optim.milestones=[18]"], label: "Fine-tuning, 36"}
  - {name: finetune, overrides: [optim.epochs=60, "optim.milestones=[30]"], label: "Fine-tuning, 60"}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0]
reference: "KDF, 24"
tables: [methods, cost]
description: >
  The later steps' length of the plateaued schedule (40 + 3 x L epochs), MinkLoc3D, seed 0.
  Command: `clpr sweep sweeps/schedule-synth.yaml --background --jobs 2`.
