name: kdf-micl-batches-plateau-synth
protocol: synth-4step
overrides:
- eval.curve_every=5
- eval.curve_environments=current
- optim.epochs=60
- optim.milestones=[30]
methods:
- name: kdf
  params:
    fusion: false
  label: Base + RKD + DKD, share 0.5
  group: triplet
  overrides:
  - memory.share=0.5
  protocol: null
- name: kdf
  params: {}
  label: KDF, share 0.5
  group: triplet
  overrides:
  - memory.share=0.5
  protocol: null
- name: micl
  params: {}
  label: MICL-T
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
reference: KDF, share 0.5
description: 'KDF with MICL''s batch composition (half of every batch''s pairs from
  the replay memory, an epoch one pass over the new data), the hypothesis for the
  failing `mR@1[KDF] >= mR@1[MICL-T]` of the plateaued Table II. Command: `clpr sweep
  sweeps/kdf-micl-batches-plateau-synth.yaml --background --jobs 2`.

  '
claims:
- mR@1[KDF, share 0.5] >= mR@1[MICL-T]
- mR@1[Base + RKD + DKD, share 0.5] >= mR@1[MICL-T]
