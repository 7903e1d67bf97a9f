# The paper's continual-learning regime on the embedded benchmark (preset `regime`,
# `clpr synth --preset regime && clpr prepare synth data/synth-regime`), MinkLoc3D.
# Its ratios are the paper's within 2x (`clpr train --config configs/regime.yaml --plan` prints
# them; docs/results.md lists them from the records):
# * replay memory of 32 pairs (64 clouds): 8.4-8.8 % of an old environment's 725-760 training
#   scans, 7.8-8.1 % of a later step's items (paper: 512 clouds of 5.5k-22k, 2-9 %; ~8 %);
# * batch expansion capped at 32: the final batch is 4.2-4.4 % of the step's environment
#   (paper: 256 of 5.5k-22k, 1-5 %); a training cloud costs the same in a batch of 16, 32 or
#   64 (benchmarks/regime_step_cost.py), so the smaller batch gives twice the updates of 64 for
#   the same time (with 64, step 1 and joint training still rose over their last third:
#   regime-schedule-synth, "Fine-tuning, 20" and "Joint, 30");
# * evaluation: 340-365 distinct queries with a true match per environment.
# Voxel 0.04 on the normalised clouds: a training cloud costs 4.3 ms against 7.5 at 0.03 and 14.8
# at 0.02 (benchmarks/regime_step_cost.py); step 1's urban Recall@1 ends 1.6 points below
# 0.03's and every step of fine-tuning and KDF levels off (sweeps/regime-voxel-coarse-synth.yaml,
# its claim registered before its cells; 0.03 against 0.02: regime-voxel-synth). The schedule,
# from the regime's learning curves at 0.03 (sweeps/regime-schedule-synth.yaml,
# regime-step-one-synth.yaml; at 0.04 regime-voxel-coarse-synth's steps level off too): step 1
# of 72 epochs, later steps of 36, each with two rate drops, x0.1 at half and at two thirds of
# the step (1e-3, 1e-4, then the paper's final 1e-5 over the last third). With the paper's one drop at
# half the regime's steps still rose over their last third at 1e-4; with the second drop at
# three quarters, the last third's first epochs at 1e-4 still rose (KDF's suburb step).
protocol: synth-4step
prepared: data/synth-regime-prepared
backbone: {name: minkloc3d, params: {voxel_size: 0.04}}
memory: {pairs: 32}
optim:
  lr: 0.001
  epochs: 36
  milestones: [18, 24]
  initial_epochs: 72
  initial_milestones: [36, 48]
batch: {max: 32, expansion_threshold: 0.3}
loss: {mining: all}
