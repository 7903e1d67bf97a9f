name: regime-schedule-synth
protocol: synth-4step
overrides:
- eval.curve_every=2
- eval.curve_environments=current
- optim.initial_epochs=48
methods:
- name: finetune
  params: {}
  label: Fine-tuning, 24 (drops at 12, 18)
  group: triplet
  overrides:
  - optim.epochs=24
  - optim.milestones=[12, 18]
  - optim.initial_milestones=[24, 36]
  protocol: null
- name: kdf
  params: {}
  label: KDF, 24 (drops at 12, 18)
  group: triplet
  overrides:
  - optim.epochs=24
  - optim.milestones=[12, 18]
  - optim.initial_milestones=[24, 36]
  protocol: null
- name: joint
  params: {}
  label: Joint, 48 (drops at 24, 36)
  group: triplet
  overrides:
  - optim.epochs=24
  - optim.milestones=[12, 18]
  - optim.initial_milestones=[24, 36]
  protocol: synth-joint
- name: finetune
  params: {}
  label: Fine-tuning, 36 (drops at 18, 27)
  group: triplet
  overrides:
  - optim.epochs=36
  - optim.milestones=[18, 27]
  - optim.initial_milestones=[24, 36]
  protocol: null
- name: kdf
  params: {}
  label: KDF, 36 (drops at 18, 27)
  group: triplet
  overrides:
  - optim.epochs=36
  - optim.milestones=[18, 27]
  - optim.initial_milestones=[24, 36]
  protocol: null
- name: finetune
  params: {}
  label: Fine-tuning, 36 (drops at 18, 24)
  group: triplet
  overrides:
  - optim.epochs=36
  - optim.milestones=[18, 24]
  - optim.initial_milestones=[24, 36]
  protocol: null
- name: kdf
  params: {}
  label: KDF, 36 (drops at 18, 24)
  group: triplet
  overrides:
  - optim.epochs=36
  - optim.milestones=[18, 24]
  - optim.initial_milestones=[24, 36]
  protocol: null
- name: finetune
  params: {}
  label: Fine-tuning, 24
  group: triplet
  overrides:
  - optim.epochs=24
  - optim.milestones=[12]
  - optim.initial_milestones=[24]
  protocol: null
- name: joint
  params: {}
  label: Joint, 48
  group: triplet
  overrides:
  - optim.epochs=24
  - optim.milestones=[12]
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
reference: KDF, 36 (drops at 18, 24)
description: 'The regime''s later-step schedule (configs/regime.yaml on preset `regime`),
  MinkLoc3D, seed 0, one machine: fine-tuning and KDF at later-step lengths 24 and
  36 with two rate drops, joint training 48 epochs, and the tries before (one drop;
  batches up to 64). Command: `clpr sweep sweeps/regime-schedule-synth.yaml --background
  --jobs 2`.

  '
claims: []
