name: demo-kernels-synth
protocol: synth-4step
overrides: []
methods:
- name: finetune
  params: {}
  label: Fine-tuning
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
    voxel_size: 0.02
seeds:
- 0
tables:
- methods
share_initial: true
reference: KDF
description: 'The demo''s cells (seed 0 of Fine-tuning and KDF, demo schedule) with
  torch''s default (non-AVX) ATen kernels (`ATEN_CPU_CAPABILITY=default`), to set
  beside the same cells with the machine''s vector kernels. Command: `ATEN_CPU_CAPABILITY=default
  clpr sweep sweeps/demo-kernels-synth.yaml --background --jobs 2`.

  '
claims: []
