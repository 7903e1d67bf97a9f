name: table4-plateau-synth
protocol: synth-4step
overrides:
- eval.curve_every=5
- eval.curve_environments=current
- optim.epochs=60
- optim.milestones=[30]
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
    voxel_size: 0.02
seeds:
- 1
- 2
- 0
tables:
- methods
- cost
- environments
share_initial: true
reference: KDF (SKL)
description: 'Table IV (the divergence of L_DKD) on the plateaued schedule of table2-plateau-synth.
  Command: `clpr sweep sweeps/table4-plateau-synth.yaml --background --jobs 2`.

  '
claims:
- mR@1[KDF (SKL)] >= mR@1[KDF (KL)]
- mR@1[KDF (SKL)] >= mR@1[KDF (JS)]
- F[KDF (SKL)] <= F[KDF (KL)]
- F[KDF (SKL)] <= F[KDF (JS)]
