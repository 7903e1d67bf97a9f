# The regime's schedule from learning curves (configs/regime.yaml, preset `regime`): step 1 of
# 48 epochs (rate drop at 24), later steps of 24 (drop at 12) or 36 (drop at 18) epochs, joint
# training 48 epochs (drop at 24) over every environment; seed 0, curves of each step's own
# environment every 2 epochs (5 points or more in every step's last third). The rule, applied
# per method: the shortest length after which every step's own environment gains <= 1 point of
# Recall@1 over its last third (clpr.results.plateau). The first try, with batch expansion up
# to 64: "Fine-tuning, 20" (later steps of 20, drop at 10) and "Joint, 30" (drop at 15); their
# curves set the regime's batch cap at 32. sweeps/regime-voxel-synth.yaml sets the regime's
# voxel 0.03 against the `small` config's 0.02 on step 1.
name: regime-schedule-synth
protocol: synth-4step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current]
methods:
  - {name: finetune, label: "Fine-tuning, 24"}
  - {name: kdf, label: "KDF, 24"}
  - {name: joint, protocol: synth-joint, label: "Joint, 48",
     overrides: [optim.initial_epochs=48, "optim.initial_milestones=[24]"]}
  - {name: finetune, overrides: [optim.epochs=36, "optim.milestones=[18]"], label: "Fine-tuning, 36"}
  - {name: kdf, overrides: [optim.epochs=36, "optim.milestones=[18]"], label: "KDF, 36"}
  - {name: finetune, label: "Fine-tuning, 20",
     overrides: [batch.max=64, optim.epochs=20, "optim.milestones=[10]"]}
  - {name: joint, protocol: synth-joint, label: "Joint, 30",
     overrides: [batch.max=64, optim.epochs=30, "optim.milestones=[15]", optim.initial_epochs=30,
                 "optim.initial_milestones=[15]"]}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.03}}
seeds: [0]
reference: "KDF, 24"
tables: [methods, cost, data]
description: >
  The regime's schedule (configs/regime.yaml on preset `regime`), MinkLoc3D, seed 0, one
  machine: fine-tuning and KDF at later-step lengths 24 and 36 and joint training 48 epochs
  (batch expansion up to 32), and the first try with batches up to 64 (fine-tuning 20, joint
  30). Command: `clpr sweep sweeps/regime-schedule-synth.yaml --background --jobs 2`.
