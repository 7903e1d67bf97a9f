name: replay-share-plateau-synth
protocol: synth-4step
overrides:
- eval.curve_every=5
- eval.curve_environments=current
- optim.epochs=60
- optim.milestones=[30]
methods:
- name: finetune
  params:
    replay: true
  label: Base
  group: triplet
  overrides: []
  protocol: null
- name: finetune
  params:
    replay: true
  label: Base, memory share 0.1
  group: triplet
  overrides:
  - memory.share=0.1
  protocol: null
backbones:
- name: minkloc3d
  params:
    voxel_size: 0.02
seeds:
- 0
- 1
tables:
- methods
- cost
- environments
share_initial: true
reference: Base
description: 'The replay memory''s share of a batch on the plateaued schedule (the
  hypothesis for Base''s suburb step not levelling off at 60 epochs where fine-tuning''s
  does). Command: `clpr sweep sweeps/replay-share-plateau-synth.yaml --background
  --jobs 2`.

  '
claims: []
