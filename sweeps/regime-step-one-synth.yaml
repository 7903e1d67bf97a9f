# How long the regime's step 1 (urban, configs/regime.yaml) and joint training must train to
# level off: 72 epochs (rate x0.1 at 36 and 54) against the 48 (24 and 36) of
# regime-schedule-synth's two-drop cells, seed 0, curves every 2 epochs; step 1 alone (protocol
# synth-first-step), joint training over every environment (synth-joint).
name: regime-step-one-synth
protocol: synth-first-step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current]
methods:
  - {name: finetune, label: "Step 1, 72 (drops at 36, 54)",
     overrides: [optim.initial_epochs=72, "optim.initial_milestones=[36, 54]"]}
  - {name: joint, protocol: synth-joint, label: "Joint, 72 (drops at 36, 54)",
     overrides: [optim.initial_epochs=72, "optim.initial_milestones=[36, 54]"]}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.03}}
seeds: [0]
tables: [methods, cost, data]
description: >
  The regime's step 1 and joint training trained 72 epochs (drops at 36 and 54), MinkLoc3D,
  seed 0: whether they level off where 48 epochs still gained over their last third. Command:
  `clpr sweep sweeps/regime-step-one-synth.yaml --background --jobs 2`.
