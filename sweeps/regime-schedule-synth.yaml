# The regime's schedule from learning curves (configs/regime.yaml, preset `regime`): step 1 of
# 48 epochs (rate drop at 24), later steps of 20 (drop at 10) or 30 (drop at 15) epochs, joint
# training 30 epochs (drop at 15) over every environment; seed 0, curves of each step's own
# environment every 2 epochs (20 epochs: 5 points in the last third, 30: 6). The rule, applied
# per method: the shortest length after which every step's own environment gains <= 1 point of
# Recall@1 over its last third (clpr.results.plateau); `clpr baseline` gives the training-free
# floor each step must end above. sweeps/regime-voxel-synth.yaml sets the regime's voxel 0.03
# against the `small` config's 0.02 on step 1.
name: regime-schedule-synth
protocol: synth-4step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current]
methods:
  - {name: finetune, overrides: [optim.epochs=20, "optim.milestones=[10]"], label: "Fine-tuning, 20"}
  - {name: kdf, overrides: [optim.epochs=20, "optim.milestones=[10]"], label: "KDF, 20"}
  - {name: finetune, label: "Fine-tuning, 30"}
  - {name: kdf, label: "KDF, 30"}
  - {name: joint, protocol: synth-joint, label: "Joint, 30",
     overrides: [optim.initial_epochs=30, "optim.initial_milestones=[15]"]}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.03}}
seeds: [0]
reference: "KDF, 30"
tables: [methods, cost]
description: >
  The regime's schedule (configs/regime.yaml on preset `regime`), MinkLoc3D, seed 0, one
  machine: fine-tuning and KDF at later-step lengths 20 and 30, and joint training 30. Command:
  `clpr sweep sweeps/regime-schedule-synth.yaml --background --jobs 2`.
