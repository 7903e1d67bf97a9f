name: schedule-synth
protocol: synth-4step
overrides:
- eval.curve_every=2
- eval.curve_environments=current
methods:
- name: finetune
  params: {}
  label: Fine-tuning, 12
  group: triplet
  overrides: []
  protocol: null
- name: finetune
  params: {}
  label: Fine-tuning, 24
  group: triplet
  overrides:
  - optim.epochs=24
  - optim.milestones=[12]
  protocol: null
- name: kdf
  params: {}
  label: KDF, 24
  group: triplet
  overrides:
  - optim.epochs=24
  - optim.milestones=[12]
  protocol: null
- name: finetune
  params: {}
  label: Fine-tuning, 36
  group: triplet
  overrides:
  - optim.epochs=36
  - optim.milestones=[18]
  protocol: null
- name: finetune
  params: {}
  label: Fine-tuning, 60
  group: triplet
  overrides:
  - optim.epochs=60
  - optim.milestones=[30]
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
share_initial: true
reference: KDF, 24
description: 'The later steps'' length of the plateaued schedule (40 + 3 x L epochs),
  MinkLoc3D, seed 0. Command: `clpr sweep sweeps/schedule-synth.yaml --background
  --jobs 2`.

  '
claims: []
