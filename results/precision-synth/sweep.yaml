name: precision-synth
protocol: synth-4step
overrides: []
methods:
- name: finetune
  params: {}
  label: Fine-tuning fp32
  group: triplet
  overrides:
  - precision=fp32
  protocol: null
- name: kdf
  params: {}
  label: KDF fp32
  group: triplet
  overrides:
  - precision=fp32
  protocol: null
- name: finetune
  params: {}
  label: Fine-tuning bf16
  group: triplet
  overrides:
  - precision=bf16
  protocol: null
- name: kdf
  params: {}
  label: KDF bf16
  group: triplet
  overrides:
  - precision=bf16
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
share_initial: true
reference: KDF fp32
description: 'bf16 autocast against fp32 on the demo schedule (MinkLoc3D, seeds 0
  and 1): the bf16 rows train and evaluate under `precision: bf16`, the fp32 rows
  are the demo''s cells. Command: `clpr sweep sweeps/precision-synth.yaml --background
  --jobs 2`.

  '
claims:
- mR@1[KDF bf16] >= mR@1[KDF fp32]
- mR@1[Fine-tuning bf16] >= mR@1[Fine-tuning fp32]
- mR@1[KDF bf16] >= mR@1[Fine-tuning bf16]
