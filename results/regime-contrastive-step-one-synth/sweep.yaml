name: regime-contrastive-step-one-synth
protocol: synth-first-step
overrides:
- eval.curve_every=2
- eval.curve_environments=current
methods:
- name: ccl
  params: {}
  label: CCL step 1, 72 (drops at 36, 48)
  group: triplet
  overrides: []
  protocol: null
- name: ccl
  params: {}
  label: CCL step 1, 108 (drops at 72, 90)
  group: triplet
  overrides:
  - optim.initial_epochs=108
  - optim.initial_milestones=[72, 90]
  protocol: null
- name: ccl
  params: {}
  label: CCL step 1, 72, rate 3e-3
  group: triplet
  overrides:
  - optim.lr=0.003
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
share_initial: true
reference: CCL step 1, 72 (drops at 36, 48)
description: 'The regime''s contrastive step 1 (CCL''s, shared by CCL, MICL-C and
  KDF-C), MinkLoc3D, seeds 0-2: the regime''s schedule against a later first rate
  drop and a higher rate. Command: `clpr sweep sweeps/regime-contrastive-step-one-synth.yaml
  --background --jobs 2`.

  '
claims:
- mR@1[CCL step 1, 108 (drops at 72, 90)] >= mR@1[CCL step 1, 72 (drops at 36, 48)]
- mR@1[CCL step 1, 72, rate 3e-3] >= mR@1[CCL step 1, 72 (drops at 36, 48)]
