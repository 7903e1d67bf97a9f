# The regime's step 1 (configs/regime.yaml: 72 epochs, drops at 36 and 48) at the `small`
# config's voxel 0.02, seed 0, curves every 2 epochs: its urban Recall@1 against the regime's
# voxel 0.03 (regime-step-one-synth's step 1, same seed and schedule), which trains ~1.8x faster
# (benchmarks/regime_step_cost.py). One step (protocol synth-first-step) keeps it cheap.
name: regime-voxel-synth
protocol: synth-first-step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current, optim.initial_epochs=72,
            "optim.initial_milestones=[36, 48]", optim.epochs=36, "optim.milestones=[18, 24]"]
methods:
  - {name: finetune, label: "Step 1, voxel 0.02"}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0]
tables: [methods, cost, data]
description: >
  The regime's step 1 at voxel 0.02 (against 0.03 in regime-step-one-synth), MinkLoc3D, seed 0.
  Command: `clpr sweep sweeps/regime-voxel-synth.yaml --background`.
