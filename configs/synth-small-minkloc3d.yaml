# The synthetic 4-step benchmark (preset small) with MinkLoc3D: the setting of the measured
# matrices in docs/results.md. Differences from the paper's real-data setting, and why:
# * lr 1e-3 (InCloud's code) and shorter schedules: the small benchmark has ~400 training scans
#   per environment, so 60 epochs at 1e-4 would mostly wait;
# * step 1 is trained longer (40 epochs) so that its recall has plateaued before step 2;
# * voxel 0.02 on the [-1, 1]-normalised clouds keeps ~3100 of 4096 points as distinct voxels
#   (0.01 keeps ~3900) and trains 2x faster on a CPU;
# * replay memory of 64 pairs: the paper's 256 pairs are ~8% of an Oxford step's clouds; on this
#   benchmark 256 pairs would outnumber a new environment's scans;
# * batch-all mining: batch-hard with 16-cloud batches stalled at the margin here
#   (docs/benchmarks.md#batch-hard-mining-stalls-on-small-cpu-batches), batch-all trains smoothly; its non-zero share is lower, hence the
#   expansion threshold of 0.3.
protocol: synth-4step
backbone: {name: minkloc3d, params: {voxel_size: 0.02}}
memory: {pairs: 64}
optim:
  lr: 0.001
  epochs: 12
  milestones: [6]
  initial_epochs: 40
  initial_milestones: [30]
batch: {expansion_threshold: 0.3}
loss: {mining: all}
