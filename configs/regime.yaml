# The paper's continual-learning regime on the embedded benchmark (preset `regime`,
# `clpr synth --preset regime && clpr prepare synth data/synth-regime`), MinkLoc3D.
# Its ratios are the paper's within 2x (`clpr train --config configs/regime.yaml --plan` prints
# them; docs/results.md lists them from the records):
# * replay memory of 32 pairs (64 clouds): 8.4-8.8 % of an old environment's 725-760 training
#   scans, 7.7-8.1 % of a later step's items (paper: 512 clouds of 5.5k-22k, 2-9 %; ~8 %);
# * batch expansion capped at 64: the final batch is 8.4-8.8 % of the step's environment
#   (paper: 256 of 5.5k-22k, 1-5 %);
# * evaluation: 342-360 distinct queries with a true match per environment.
# Voxel 0.03 on the normalised clouds keeps ~1300 of 4096 points as distinct voxels (0.02:
# ~2300) and trains ~1.8x faster on a CPU (benchmarks/regime_step_cost.py); its step-1 recall
# against 0.02's is in docs/results.md (regime-schedule-synth). The schedule: step 1 of 48 epochs
# (rate drop at 24: its last third is after the drop; 40 with the drop at 30 still gained 2.0
# points over its last third, across the drop), later steps of the length the regime's learning
# curves chose (sweeps/regime-schedule-synth.yaml), the drop at half of each.
protocol: synth-4step
prepared: data/synth-regime-prepared
backbone: {name: minkloc3d, params: {voxel_size: 0.03}}
memory: {pairs: 32}
optim:
  lr: 0.001
  epochs: 30
  milestones: [15]
  initial_epochs: 48
  initial_milestones: [24]
batch: {max: 64, expansion_threshold: 0.3}
loss: {mining: all}
