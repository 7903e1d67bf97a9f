# The regime's step 1 (urban, configs/regime.yaml) and joint training, 72 epochs with the
# regime's two rate drops (x0.1 at 36 and 48, half and two thirds): whether they level off where
# 48 epochs (drops at 24 and 36, regime-schedule-synth) still gained over their last third; seed
# 0, curves every 2 epochs; step 1 alone (protocol synth-first-step), joint training over every
# environment (synth-joint). Rows state their whole schedule.
name: regime-step-one-synth
protocol: synth-first-step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current, optim.initial_epochs=72,
            "optim.initial_milestones=[36, 48]", optim.epochs=36, "optim.milestones=[18, 24]"]
methods:
  - {name: finetune, label: "Step 1, 72 (drops at 36, 48)"}
  - {name: joint, protocol: synth-joint, label: "Joint, 72 (drops at 36, 48)"}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.03}}
seeds: [0]
tables: [methods, cost, data]
description: >
  The regime's step 1 and joint training, 72 epochs (drops at 36 and 48), MinkLoc3D, seed 0:
  whether they level off where 48 epochs still gained over their last third. Command:
  `clpr sweep sweeps/regime-step-one-synth.yaml --background --jobs 2`.
