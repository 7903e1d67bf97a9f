name: beyond-kdf-plateau-synth
protocol: synth-4step
overrides:
- eval.curve_every=5
- eval.curve_environments=current
- optim.epochs=60
- optim.milestones=[30]
methods:
- name: kdf
  params: {}
  label: KDF
  group: triplet
  overrides: []
  protocol: null
- name: kdf-plus
  params: {}
  label: KDF+ (loss-aware + rehearsal)
  group: triplet
  overrides:
  - memory.policy=loss_aware
  protocol: null
- name: kdf-compact
  params: {}
  label: KDF compact fusion
  group: triplet
  overrides: []
  protocol: null
- name: kdf
  params: {}
  label: KDF + coverage memory
  group: triplet
  overrides:
  - memory.policy=coverage
  protocol: null
- name: kdf
  params: {}
  label: KDF + loss-aware memory
  group: triplet
  overrides:
  - memory.policy=loss_aware
  protocol: null
- name: kdf-plus
  params: {}
  label: KDF + rehearsal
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
reference: KDF
description: 'Beyond KDF (KDF+, its memory policy and rehearsal apart, LifelongPR''s
  coverage memory, compact fusion) on the plateaued schedule of table2-plateau-synth,
  MinkLoc3D, seeds 0-2. Command: `clpr sweep sweeps/beyond-kdf-plateau-synth.yaml
  --background --jobs 2`.

  '
claims:
- mR@1[KDF+ (loss-aware + rehearsal)] >= mR@1[KDF]
- F[KDF+ (loss-aware + rehearsal)] <= F[KDF]
- mR@1[KDF] >= mR@1[KDF compact fusion]
