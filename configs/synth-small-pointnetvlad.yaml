# The synthetic 4-step benchmark (preset small) with PointNetVLAD, on a CPU budget. PointNetVLAD
# trains at ~4 clouds/s on the 2-core machine (docs/benchmarks.md#backbones), so the MinkLoc3D
# schedule (40 + 3 x 12 epochs) would take ~8 h per method; this one (12 + 3 x 4) took 28.6 min of
# epochs for the shared step 1 and 26-42 min per method for steps 2-4 (measured 2026-12-13): ~4.1 h
# for the six triplet methods.
# batch.max 113 (the 7th expansion from 16, not 256): PointNetVLAD keeps ~136 MB of activations per
# 4096-point cloud for the backward pass, measured peak RSS 16.9 GB at batch 113; batch 158 went past
# 19 GB and 256 would need ~36 GB, more than the 24 GB machine has.
# Otherwise as configs/synth-small-minkloc3d.yaml (lr 1e-3, memory 64 pairs, batch-all).
# precision auto: bf16 autocast where the CPU has native bf16 (1.69x faster fwd+bwd on the Xeon,
# 2.5x on the AVX512-BF16 EPYC; NetVLAD aggregates in fp32; bf16 recall measured on MinkLoc3D and
# TransLoc3D, not on PointNetVLAD: docs/benchmarks.md#precision-and-speed).
protocol: synth-4step
precision: auto
backbone: {name: pointnetvlad}
memory: {pairs: 64}
optim:
  lr: 0.001
  epochs: 4
  milestones: [3]
  initial_epochs: 12
  initial_milestones: [9]
batch: {expansion_threshold: 0.3, max: 113}
loss: {mining: all}
