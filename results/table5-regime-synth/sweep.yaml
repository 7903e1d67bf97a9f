name: table5-regime-synth
protocol: synth-4step
overrides:
- eval.curve_every=2
- eval.curve_environments=current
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
    dkd: false
  label: Base + fusion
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
    dkd: false
  label: Base + RKD + fusion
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
  params: {}
  label: KDF
  group: triplet
  overrides: []
  protocol: null
backbones:
- name: minkloc3d
  params:
    voxel_size: 0.04
seeds:
- 0
- 1
- 2
tables:
- methods
- cost
- environments
- data
share_initial: true
reference: KDF
description: 'Table V in the paper''s regime (preset `regime`, configs/regime.yaml),
  MinkLoc3D, seeds 0-2 on one machine. Command: `clpr sweep sweeps/table5-regime-synth.yaml
  --background --jobs 2`.

  '
claims:
- mR@1[Base + RKD] >= mR@1[Base]
- mR@1[Base + DKD] >= mR@1[Base]
- mR@1[Base + fusion] >= mR@1[Base]
- mR@1[Base + RKD + DKD] >= mR@1[Base + RKD]
- mR@1[Base + RKD + DKD] >= mR@1[Base + DKD]
- mR@1[Base + RKD + fusion] >= mR@1[Base + RKD]
- mR@1[Base + RKD + fusion] >= mR@1[Base + fusion]
- mR@1[Base + DKD + fusion] >= mR@1[Base + DKD]
- mR@1[Base + DKD + fusion] >= mR@1[Base + fusion]
- mR@1[KDF] >= mR@1[Base]
- mR@1[KDF] >= mR@1[Base + RKD]
- mR@1[KDF] >= mR@1[Base + DKD]
- mR@1[KDF] >= mR@1[Base + fusion]
- mR@1[KDF] >= mR@1[Base + RKD + DKD]
- mR@1[KDF] >= mR@1[Base + RKD + fusion]
- mR@1[KDF] >= mR@1[Base + DKD + fusion]
