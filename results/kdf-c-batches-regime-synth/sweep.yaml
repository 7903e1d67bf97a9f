name: kdf-c-batches-regime-synth
protocol: synth-4step
overrides:
- eval.curve_every=2
- eval.curve_environments=current
methods:
- name: ccl
  params: {}
  label: CCL
  group: triplet
  overrides: []
  protocol: null
- name: micl
  params:
    place: contrastive
  label: MICL-C
  group: triplet
  overrides: []
  protocol: null
- name: kdf-c
  params: {}
  label: KDF-C
  group: triplet
  overrides: []
  protocol: null
- name: kdf-c
  params: {}
  label: KDF-C, MICL's batches
  group: triplet
  overrides:
  - memory.share=0.5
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
share_initial: true
reference: KDF-C, MICL's batches
description: 'KDF-C with MICL''s batch rule (half of every batch''s pairs from the
  memory) beside Table II''s contrastive rows, the test of KDF-C''s place in the regime''s
  contrastive group. Command: `clpr sweep sweeps/kdf-c-batches-regime-synth.yaml --background
  --jobs 2`.

  '
claims:
- mR@1[KDF-C, MICL's batches] >= mR@1[CCL]
- mR@1[KDF-C, MICL's batches] >= mR@1[MICL-C]
- mR@1[KDF-C, MICL's batches] >= mR@1[KDF-C]
