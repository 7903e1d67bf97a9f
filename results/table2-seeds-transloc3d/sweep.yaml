name: table2-seeds-transloc3d
protocol: synth-4step
overrides:
- precision=auto
- batch.max=48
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
- name: transloc3d
  params: {}
seeds:
- 0
tables:
- methods
- generalization
- cost
share_initial: true
reference: KDF
description: 'TransLoc3D through the continual protocol (`small`, synth-4step): fine-tuning
  and KDF, seed 0, the demo schedule (10 + 3 x 3 epochs), with what each cell cost.
  Command: `clpr sweep sweeps/table2-seeds-transloc3d.yaml --background --jobs 2`.

  '
claims: []
