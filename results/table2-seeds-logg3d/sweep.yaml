name: table2-seeds-logg3d
protocol: synth-4step
overrides:
- precision=auto
- batch.max=64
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
- name: incloud
  params: {}
  label: InCloud
  group: triplet
  overrides: []
  protocol: null
- name: lwf
  params: {}
  label: LwF
  group: triplet
  overrides: []
  protocol: null
- name: ewc
  params: {}
  label: EWC
  group: triplet
  overrides: []
  protocol: null
- name: micl
  params: {}
  label: MICL-T
  group: triplet
  overrides: []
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
- name: kdf-c
  params: {}
  label: KDF-C
  group: contrastive
  overrides: []
  protocol: null
backbones:
- name: logg3d
  params: {}
seeds:
- 0
tables:
- methods
- generalization
share_initial: true
reference: KDF
description: null
claims: []
