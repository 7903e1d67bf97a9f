name: kdf-memory-share-plateau-synth
protocol: synth-4step
overrides:
- eval.curve_every=5
- eval.curve_environments=current
- optim.epochs=60
- optim.milestones=[30]
- memory.share=0.1
methods:
- name: kdf
  params:
    rkd: false
    fusion: false
  label: Base + DKD, share 0.1
  group: triplet
  overrides: []
  protocol: null
- name: kdf
  params:
    fusion: false
  label: Base + RKD + DKD, share 0.1
  group: triplet
  overrides: []
  protocol: null
- name: kdf
  params:
    rkd: false
  label: Base + DKD + fusion, share 0.1
  group: triplet
  overrides: []
  protocol: null
- name: kdf
  params: {}
  label: KDF, share 0.1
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
tables:
- methods
- cost
- environments
share_initial: true
reference: KDF, share 0.1
description: 'KDF''s L_RKD beside L_DKD and fusion with the replay memory held to
  a tenth of each batch''s pairs, so that the suburb step levels off (the hypothesis
  for the failing `mR@1[Base + RKD + DKD + fusion (KDF)] >= mR@1[Base + DKD + fusion]`).
  Command: `clpr sweep sweeps/kdf-memory-share-plateau-synth.yaml --background --jobs
  2`.

  '
claims:
- mR@1[KDF, share 0.1] >= mR@1[Base + DKD + fusion, share 0.1]
- mR@1[Base + RKD + DKD, share 0.1] >= mR@1[Base + DKD, share 0.1]
