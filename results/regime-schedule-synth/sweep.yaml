name: regime-schedule-synth
protocol: synth-4step
overrides:
- eval.curve_every=2
- eval.curve_environments=current
methods:
- name: finetune
  params: {}
  label: Fine-tuning, 24 (drops at 12, 18)
  group: triplet
  overrides: []
  protocol: null
- name: kdf
  params: {}
  label: KDF, 24 (drops at 12, 18)
  group: triplet
  overrides: []
  protocol: null
- name: joint
  params: {}
  label: Joint, 48 (drops at 24, 36)
  group: triplet
  overrides:
  - optim.initial_epochs=48
  - optim.initial_milestones=[24, 36]
  protocol: synth-joint
- name: finetune
  params: {}
  label: Fine-tuning, 36 (drops at 18, 27)
  group: triplet
  overrides:
  - optim.epochs=36
  - optim.milestones=[18, 27]
  protocol: null
- name: kdf
  params: {}
  label: KDF, 36 (drops at 18, 27)
  group: triplet
  overrides:
  - optim.epochs=36
  - optim.milestones=[18, 27]
  protocol: null
- name: finetune
  params: {}
  label: Fine-tuning, 24
  group: triplet
  overrides:
  - optim.milestones=[12]
  - optim.initial_milestones=[24]
  protocol: null
- name: joint
  params: {}
  label: Joint, 48
  group: triplet
  overrides:
  - optim.milestones=[12]
  - optim.initial_epochs=48
  - optim.initial_milestones=[24]
  protocol: synth-joint
- name: finetune
  params: {}
  label: Fine-tuning, 20
  group: triplet
  overrides:
  - batch.max=64
  - optim.epochs=20
  - optim.milestones=[10]
  - optim.initial_milestones=[24]
  protocol: null
- name: joint
  params: {}
  label: Joint, 30
  group: triplet
  overrides:
  - batch.max=64
  - optim.epochs=30
  - optim.milestones=[15]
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
- data
share_initial: true
reference: KDF, 24 (drops at 12, 18)
description: 'The regime''s schedule (configs/regime.yaml on preset `regime`), MinkLoc3D,
  seed 0, one machine: fine-tuning and KDF at later-step lengths 24 and 36 and joint
  training 48 epochs, each step with two rate drops; the tries before it, with one
  drop at half of each step (batch expansion up to 32) and with batches up to 64.
  Command: `clpr sweep sweeps/regime-schedule-synth.yaml --background --jobs 2`.

  '
claims: []
