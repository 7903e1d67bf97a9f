# `make demo`: configs/synth-small-minkloc3d.yaml with much shorter schedules (10 + 3 x 3 epochs) so that installing,
# generating the benchmark and running fine-tuning and KDF side by side fit in 15 minutes on a
# 2-core CPU (docs/benchmarks.md has the measured time). Step 1 is shared by the two methods.
protocol: synth-4step
backbone: {name: minkloc3d, params: {voxel_size: 0.02}}
memory: {pairs: 64}
optim:
  lr: 0.001
  epochs: 3
  milestones: [2]
  initial_epochs: 10
  initial_milestones: [8]
batch: {expansion_threshold: 0.3}
loss: {mining: all}
