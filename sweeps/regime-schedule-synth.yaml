# The regime's later-step schedule from learning curves (configs/regime.yaml, preset `regime`),
# seed 0, curves of each step's own environment every 2 epochs (5 points or more in every step's
# last third). The rule, applied per method: the shortest length after which every step's own
# environment gains <= 1 point of Recall@1 over its last third (clpr.results.plateau). Every row
# states its whole schedule, so that the config's choice does not change what a row measured.
# The tries, in the order they ran: batch expansion up to 64 and one rate drop at half
# ("Fine-tuning, 20", "Joint, 30"); up to 32, one drop ("Fine-tuning, 24", "Joint, 48"); two
# drops, at half and three quarters ("... (drops at 12, 18)" and the like); two drops, at half
# and two thirds, the regime's ("... 36 (drops at 18, 24)"). The cells of one step-1 schedule
# share their step 1 (48 epochs here; the regime's 72-epoch step 1 and joint training are
# sweeps/regime-step-one-synth.yaml's). sweeps/regime-voxel-synth.yaml sets the regime's voxel
# 0.03 against the `small` config's 0.02 on step 1.
name: regime-schedule-synth
protocol: synth-4step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current, optim.initial_epochs=48]
methods:
  - {name: finetune, label: "Fine-tuning, 24 (drops at 12, 18)",
     overrides: [optim.epochs=24, "optim.milestones=[12, 18]", "optim.initial_milestones=[24, 36]"]}
  - {name: kdf, label: "KDF, 24 (drops at 12, 18)",
     overrides: [optim.epochs=24, "optim.milestones=[12, 18]", "optim.initial_milestones=[24, 36]"]}
  - {name: joint, protocol: synth-joint, label: "Joint, 48 (drops at 24, 36)",
     overrides: [optim.epochs=24, "optim.milestones=[12, 18]", "optim.initial_milestones=[24, 36]"]}
  - {name: finetune, label: "Fine-tuning, 36 (drops at 18, 27)",
     overrides: [optim.epochs=36, "optim.milestones=[18, 27]", "optim.initial_milestones=[24, 36]"]}
  - {name: kdf, label: "KDF, 36 (drops at 18, 27)",
     overrides: [optim.epochs=36, "optim.milestones=[18, 27]", "optim.initial_milestones=[24, 36]"]}
  - {name: finetune, label: "Fine-tuning, 36 (drops at 18, 24)",
     overrides: [optim.epochs=36, "optim.milestones=[18, 24]", "optim.initial_milestones=[24, 36]"]}
  - {name: kdf, label: "KDF, 36 (drops at 18, 24)",
     overrides: [optim.epochs=36, "optim.milestones=[18, 24]", "optim.initial_milestones=[24, 36]"]}
  - {name: finetune, label: "Fine-tuning, 24",
     overrides: [optim.epochs=24, "optim.milestones=[12]", "optim.initial_milestones=[24]"]}
  - {name: joint, protocol: synth-joint, label: "Joint, 48",
     overrides: [optim.epochs=24, "optim.milestones=[12]", "optim.initial_milestones=[24]"]}
  - {name: finetune, label: "Fine-tuning, 20",
     overrides: [batch.max=64, optim.epochs=20, "optim.milestones=[10]",
                 "optim.initial_milestones=[24]"]}
  - {name: joint, protocol: synth-joint, label: "Joint, 30",
     overrides: [batch.max=64, optim.epochs=30, "optim.milestones=[15]", optim.initial_epochs=30,
                 "optim.initial_milestones=[15]"]}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.03}}
seeds: [0]
reference: "KDF, 36 (drops at 18, 24)"
tables: [methods, cost, data]
description: >
  The regime's later-step schedule (configs/regime.yaml on preset `regime`), MinkLoc3D, seed 0,
  one machine: fine-tuning and KDF at later-step lengths 24 and 36 with two rate drops, joint
  training 48 epochs, and the tries before (one drop; batches up to 64). Command:
  `clpr sweep sweeps/regime-schedule-synth.yaml --background --jobs 2`.
