name: table2-seeds-synth
protocol: synth-4step
overrides: []
methods:
- name: finetune
  params: {}
  label: Fine-tuning
  group: triplet
  overrides: []
- name: lwf
  params: {}
  label: LwF
  group: triplet
  overrides: []
- name: ewc
  params: {}
  label: EWC
  group: triplet
  overrides: []
- name: incloud
  params: {}
  label: InCloud
  group: triplet
  overrides: []
- name: micl
  params: {}
  label: MICL-T
  group: triplet
  overrides: []
- name: kdf
  params: {}
  label: KDF
  group: triplet
  overrides: []
- name: ccl
  params: {}
  label: CCL
  group: contrastive
  overrides: []
- name: micl
  params:
    place: contrastive
  label: MICL-C
  group: contrastive
  overrides: []
- name: kdf-c
  params: {}
  label: KDF-C
  group: contrastive
  overrides: []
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
- generalization
share_initial: true
reference: KDF
description: 'Table II on the embedded benchmark (`small`, synth-4step), MinkLoc3D,
  demo schedule (10 + 3 x 3 epochs: step 1 has not plateaued). Command: `clpr sweep
  sweeps/table2-seeds-synth.yaml --background --jobs 2`.

  '
claims:
- F[KDF] <= 0.17 * F[Fine-tuning]
- mR@1[KDF] >= mR@1[InCloud]
- mR@1[LwF] >= mR@1[Fine-tuning]
- mR@1[EWC] >= mR@1[Fine-tuning]
- mR@1[KDF-C] >= mR@1[CCL]
- mR@1[KDF-C] >= mR@1[MICL-C]
