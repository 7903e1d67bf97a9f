name: table4-regime-synth
protocol: synth-4step
overrides:
- eval.curve_every=2
- eval.curve_environments=current
methods:
- name: kdf
  params:
    divergence: kl
  label: KDF (KL)
  group: triplet
  overrides: []
  protocol: null
- name: kdf
  params:
    divergence: js
  label: KDF (JS)
  group: triplet
  overrides: []
  protocol: null
- name: kdf
  params: {}
  label: KDF (SKL)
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
reference: KDF (SKL)
description: 'Table IV in the paper''s regime (preset `regime`, configs/regime.yaml),
  MinkLoc3D, seeds 0-2 on one machine. Command: `clpr sweep sweeps/table4-regime-synth.yaml
  --background --jobs 2`.

  '
claims:
- mR@1[KDF (SKL)] >= mR@1[KDF (KL)]
- mR@1[KDF (SKL)] >= mR@1[KDF (JS)]
- F[KDF (SKL)] <= F[KDF (KL)]
- F[KDF (SKL)] <= F[KDF (JS)]
