# The frozen teacher's batch-norm mode on one baseline: clpr's default (eval, running statistics)
# against the baselines' code (train: each batch's statistics; InCloud, CCL and MICL never call
# eval() on it). Demo schedule (10 + 3 x 3 epochs), MinkLoc3D, two seeds; docs/methods.md.
name: teacher-mode-synth
protocol: synth-4step
config: ../configs/demo.yaml
methods:
  - {name: incloud, label: "InCloud (teacher eval)"}
  - {name: incloud, overrides: [teacher.mode=train], label: "InCloud (teacher train)"}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0, 1]
tables: [methods]
