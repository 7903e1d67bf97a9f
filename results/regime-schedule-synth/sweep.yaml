name: regime-schedule-synth
protocol: synth-4step
overrides:
- eval.curve_every=2
- eval.curve_environments=current
methods:
- name: finetune
  params: {}
  label: Fine-tuning, 20
  group: triplet
  overrides:
  - optim.epochs=20
  - optim.milestones=[10]
  protocol: null
- name: kdf
  params: {}
  label: KDF, 20
  group: triplet
  overrides:
  - optim.epochs=20
  - optim.milestones=[10]
  protocol: null
- name: finetune
  params: {}
  label: Fine-tuning, 30
  group: triplet
  overrides: []
  protocol: null
- name: kdf
  params: {}
  label: KDF, 30
  group: triplet
  overrides: []
  protocol: null
- name: joint
  params: {}
  label: Joint, 30
  group: triplet
  overrides:
  - optim.initial_epochs=30
  - optim.initial_milestones=[15]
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
share_initial: true
reference: KDF, 30
description: 'The regime''s schedule (configs/regime.yaml on preset `regime`), MinkLoc3D,
  seed 0, one machine: fine-tuning and KDF at later-step lengths 20 and 30, and joint
  training 30. Command: `clpr sweep sweeps/regime-schedule-synth.yaml --background
  --jobs 2`.

  '
claims: []
