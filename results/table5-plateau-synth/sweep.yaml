name: table5-plateau-synth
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
- name: kdf
  params:
    dkd: false
    fusion: false
  label: Base + RKD
  group: triplet
  overrides: []
  protocol: null
- name: kdf
  params: {}
  label: Base + RKD + DKD + fusion (KDF)
  group: triplet
  overrides: []
  protocol: null
- name: kdf
  params:
    rkd: false
    fusion: false
  label: Base + DKD
  group: triplet
  overrides: []
  protocol: null
- name: kdf
  params:
    rkd: false
  label: Base + DKD + fusion
  group: triplet
  overrides: []
  protocol: null
- name: kdf
  params:
    fusion: false
  label: Base + RKD + DKD
  group: triplet
  overrides: []
  protocol: null
- name: kdf
  params:
    rkd: false
    dkd: false
  label: Base + fusion
  group: triplet
  overrides: []
  protocol: null
- name: kdf
  params:
    dkd: false
  label: Base + RKD + fusion
  group: triplet
  overrides: []
  protocol: null
backbones:
- name: minkloc3d
  params:
    voxel_size: 0.02
seeds:
- 0
- 1
- 2
tables:
- methods
- cost
- environments
share_initial: true
reference: Base + RKD + DKD + fusion (KDF)
description: 'Table V (ablation of KDF''s parts) on the plateaued schedule of table2-plateau-synth.
  Command: `clpr sweep sweeps/table5-plateau-synth.yaml --background --jobs 2`.

  '
claims:
- mR@1[Base + RKD] >= mR@1[Base]
- mR@1[Base + DKD] >= mR@1[Base]
- mR@1[Base + RKD + DKD + fusion (KDF)] >= mR@1[Base + DKD + fusion]
- mR@1[Base + RKD + DKD + fusion (KDF)] >= mR@1[Base]
- mR@1[Base + RKD + DKD] >= mR@1[Base + DKD]
