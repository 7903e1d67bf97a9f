# The regime's schedule from learning curves (configs/regime.yaml, preset `regime`), seed 0,
# curves of each step's own environment every 2 epochs (5 points or more in every step's last
# third). The rule, applied per method: the shortest length after which every step's own
# environment gains <= 1 point of Recall@1 over its last third (clpr.results.plateau).
# The regime's schedule: step 1 of 48 epochs, rate x0.1 at 24 and 36; later steps of 24 (x0.1 at
# 12 and 18) or 36 (18 and 27) epochs; joint training 48 epochs (24 and 36) over every
# environment. The tries before it, kept as evidence: one rate drop at half of each step
# ("Fine-tuning, 24", "Joint, 48"; batch expansion up to 32), and batch expansion up to 64
# ("Fine-tuning, 20", "Joint, 30"). sweeps/regime-voxel-synth.yaml sets the regime's voxel 0.03
# against the `small` config's 0.02 on step 1.
name: regime-schedule-synth
protocol: synth-4step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current]
methods:
  - {name: finetune, label: "Fine-tuning, 24 (drops at 12, 18)"}
  - {name: kdf, label: "KDF, 24 (drops at 12, 18)"}
  - {name: joint, protocol: synth-joint, label: "Joint, 48 (drops at 24, 36)",
     overrides: [optim.initial_epochs=48, "optim.initial_milestones=[24, 36]"]}
  - {name: finetune, overrides: [optim.epochs=36, "optim.milestones=[18, 27]"],
     label: "Fine-tuning, 36 (drops at 18, 27)"}
  - {name: kdf, overrides: [optim.epochs=36, "optim.milestones=[18, 27]"],
     label: "KDF, 36 (drops at 18, 27)"}
  - {name: finetune, label: "Fine-tuning, 24",
     overrides: ["optim.milestones=[12]", "optim.initial_milestones=[24]"]}
  - {name: joint, protocol: synth-joint, label: "Joint, 48",
     overrides: ["optim.milestones=[12]", optim.initial_epochs=48, "optim.initial_milestones=[24]"]}
  - {name: finetune, label: "Fine-tuning, 20",
     overrides: [batch.max=64, optim.epochs=20, "optim.milestones=[10]",
                 "optim.initial_milestones=[24]"]}
  - {name: joint, protocol: synth-joint, label: "Joint, 30",
     overrides: [batch.max=64, optim.epochs=30, "optim.milestones=[15]", optim.initial_epochs=30,
                 "optim.initial_milestones=[15]"]}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.03}}
seeds: [0]
reference: "KDF, 24 (drops at 12, 18)"
tables: [methods, cost, data]
description: >
  The regime's schedule (configs/regime.yaml on preset `regime`), MinkLoc3D, seed 0, one
  machine: fine-tuning and KDF at later-step lengths 24 and 36 and joint training 48 epochs,
  each step with two rate drops; the tries before it, with one drop at half of each step (batch
  expansion up to 32) and with batches up to 64. Command:
  `clpr sweep sweeps/regime-schedule-synth.yaml --background --jobs 2`.
