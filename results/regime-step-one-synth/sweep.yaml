name: regime-step-one-synth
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
  label: Step 1, 72 (drops at 36, 48)
  group: triplet
  overrides: []
  protocol: null
- name: joint
  params: {}
  label: Joint, 72 (drops at 36, 48)
  group: triplet
  overrides: []
  protocol: synth-joint
backbones:
- name: minkloc3d
  params:
    voxel_size: 0.03
seeds:
- 0
tables:
- methods
- cost
- data
share_initial: true
reference: null
description: 'The regime''s step 1 and joint training, 72 epochs (drops at 36 and
  48), MinkLoc3D, seed 0: whether they level off where 48 epochs still gained over
  their last third. Command: `clpr sweep sweeps/regime-step-one-synth.yaml --background
  --jobs 2`.

  '
claims: []
