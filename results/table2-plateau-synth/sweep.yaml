name: table2-plateau-synth
protocol: synth-4step
overrides:
- eval.curve_every=5
- eval.curve_environments=current
- optim.epochs=60
- optim.milestones=[30]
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
  overrides:
  - optim.initial_epochs=60
  - optim.initial_milestones=[30]
  protocol: synth-joint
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
    voxel_size: 0.02
seeds:
- 0
- 1
- 2
tables:
- methods
- generalization
- cost
- environments
share_initial: true
reference: KDF
description: 'Table II on the embedded benchmark (`small`, synth-4step), MinkLoc3D,
  plateaued schedule (40 + 3 x 60 epochs, the later steps'' length as schedule-synth
  chose it; joint training 60 epochs over every environment). Command: `clpr sweep
  sweeps/table2-plateau-synth.yaml --background --jobs 2`.

  '
claims:
- F[KDF] <= 0.17 * F[Fine-tuning]
- mR@1[KDF] >= mR@1[Joint] - 3
- mR@1[KDF] >= mR@1[InCloud]
- mR@1[KDF] >= mR@1[MICL-T]
- mR@1[LwF] >= mR@1[Fine-tuning]
- mR@1[EWC] >= mR@1[Fine-tuning]
- mR@1[KDF-C] >= mR@1[CCL]
- mR@1[KDF-C] >= mR@1[MICL-C]
