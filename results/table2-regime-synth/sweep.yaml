name: table2-regime-synth
protocol: synth-4step
overrides:
- eval.curve_every=2
- eval.curve_environments=current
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
- name: joint
  params: {}
  label: Joint
  group: triplet
  overrides: []
  protocol: synth-joint
- name: incloud
  params: {}
  label: InCloud
  group: triplet
  overrides: []
  protocol: null
- name: micl
  params: {}
  label: MICL-T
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
- name: kdf
  params: {}
  label: KDF, MICL's batches
  group: triplet
  overrides:
  - memory.share=0.5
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
- name: minkloc3d
  params:
    voxel_size: 0.04
seeds:
- 0
- 1
- 2
tables:
- methods
- generalization
- cost
- environments
- data
share_initial: true
reference: KDF
description: 'Table II in the paper''s regime (preset `regime`, configs/regime.yaml),
  MinkLoc3D, seeds 0-2 on one machine; joint training 72 epochs over every environment.
  Command: `clpr sweep sweeps/table2-regime-synth.yaml --background --jobs 2`.

  '
claims:
- mR@1[KDF] >= mR@1[Fine-tuning]
- mR@1[KDF] >= mR@1[LwF]
- mR@1[KDF] >= mR@1[EWC]
- mR@1[KDF] >= mR@1[InCloud]
- mR@1[KDF] >= mR@1[MICL-T]
- F[KDF] <= F[Fine-tuning]
- F[KDF] <= F[LwF]
- F[KDF] <= F[EWC]
- F[KDF] <= F[InCloud]
- F[KDF] <= F[MICL-T]
- F[KDF] <= 0.17 * F[Fine-tuning]
- mR@1[KDF] >= mR@1[InCloud] + 5.5
- mR@1[LwF] >= mR@1[Fine-tuning]
- mR@1[EWC] >= mR@1[Fine-tuning]
- mR@1[Joint] >= mR@1[Fine-tuning]
- mR@1[Joint] >= mR@1[LwF]
- mR@1[Joint] >= mR@1[EWC]
- mR@1[Joint] >= mR@1[InCloud]
- mR@1[Joint] >= mR@1[MICL-T]
- mR@1[Joint] >= mR@1[KDF]
- mR@1[Joint] >= mR@1[CCL]
- mR@1[Joint] >= mR@1[MICL-C]
- mR@1[Joint] >= mR@1[KDF-C]
- mR@1[KDF] >= mR@1[Joint] - 3
- mR@1[KDF] <= mR@1[Joint] + 3
- mR@1[KDF-C] >= mR@1[CCL]
- mR@1[KDF-C] >= mR@1[MICL-C]
- mR@1[KDF] >= mR@1[KDF, MICL's batches]
