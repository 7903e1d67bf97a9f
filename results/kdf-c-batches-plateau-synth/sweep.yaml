name: kdf-c-batches-plateau-synth
protocol: synth-4step
overrides:
- eval.curve_every=5
- eval.curve_environments=current
- optim.epochs=60
- optim.milestones=[30]
methods:
- name: kdf-c
  params:
    fusion: false
  label: KDF-C without fusion, share 0.5
  group: contrastive
  overrides:
  - memory.share=0.5
  protocol: null
- name: kdf-c
  params: {}
  label: KDF-C, share 0.5
  group: contrastive
  overrides:
  - memory.share=0.5
  protocol: null
- name: ccl
  params: {}
  label: CCL
  group: contrastive
  overrides: []
  protocol: null
- name: micl
  params:
    place: contrastive
  label: MICL-C
  group: contrastive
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
reference: KDF-C, share 0.5
description: 'KDF-C with CCL''s and MICL''s batch composition (half of every batch''s
  pairs from the replay memory, an epoch one pass over the new data), the hypothesis
  for the failing `mR@1[KDF-C] >= mR@1[CCL]` and `>= mR@1[MICL-C]` of the plateaued
  Table II. Command: `clpr sweep sweeps/kdf-c-batches-plateau-synth.yaml --seed 0
  --background`.

  '
claims:
- mR@1[KDF-C, share 0.5] >= mR@1[CCL]
- mR@1[KDF-C, share 0.5] >= mR@1[MICL-C]
- mR@1[KDF-C without fusion, share 0.5] >= mR@1[CCL]
