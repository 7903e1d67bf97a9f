# The soft-rank temperature of KDF's L_RKD (tau, in units of the teacher batch's mean pairwise
# distance, tau_scale: distance) on the embedded benchmark with the demo schedule (10 + 3 x 3
# epochs), two seeds: the measurement behind the default (docs/methods.md). On MinkLoc3D after
# step 1 the mean pairwise distance is ~1.85, so tau 0.05 is about the earlier absolute 0.1.
name: kdf-tau-synth
protocol: synth-4step
config: ../configs/demo.yaml
methods:
  - {name: kdf, params: {tau: 0.01}, label: "KDF tau 0.01"}
  - {name: kdf, params: {tau: 0.05}, label: "KDF tau 0.05"}
  - {name: kdf, params: {tau: 0.1}, label: "KDF tau 0.1"}
  - {name: kdf, params: {tau: 0.25}, label: "KDF tau 0.25"}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0, 1]
reuse_sweeps: [table2-seeds-synth]  # folders beside this one's: shared cells, step 1s
tables: [methods]
