name: regime-voxel-synth
protocol: synth-first-step
overrides:
- eval.curve_every=2
- eval.curve_environments=current
- optim.initial_epochs=72
- optim.initial_milestones=[36, 48]
- optim.epochs=36
- optim.milestones=[18, 24]
methods:
- name: finetune
  params: {}
  label: Step 1, voxel 0.02
  group: triplet
  overrides: []
  protocol: null
backbones:
- name: minkloc3d
  params:
    voxel_size: 0.02
seeds:
- 0
tables:
- methods
- cost
- data
share_initial: true
reference: null
description: 'The regime''s step 1 at voxel 0.02 (against 0.03 in regime-step-one-synth),
  MinkLoc3D, seed 0. Command: `clpr sweep sweeps/regime-voxel-synth.yaml --background`.

  '
claims: []
