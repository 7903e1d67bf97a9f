# Step 1 of the regime (configs/regime.yaml) at the `small` config's voxel 0.02, seed 0, curves
# every 2 epochs: its urban Recall@1 against the regime's voxel 0.03 (the step 1 of
# sweeps/regime-schedule-synth.yaml, same seed and schedule), which trains ~1.8x faster
# (benchmarks/regime_step_cost.py). One step (protocol synth-first-step) keeps it cheap.
name: regime-voxel-synth
protocol: synth-first-step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current]
methods:
  - {name: finetune, label: "Step 1, voxel 0.02"}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0]
tables: [methods, cost, data]
description: >
  The regime's step 1 at voxel 0.02 (against 0.03 in regime-schedule-synth), MinkLoc3D, seed 0.
  Command: `clpr sweep sweeps/regime-voxel-synth.yaml --background`.
