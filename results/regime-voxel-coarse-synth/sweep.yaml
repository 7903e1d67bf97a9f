name: regime-voxel-coarse-synth
protocol: synth-4step
overrides:
- eval.curve_every=2
- eval.curve_environments=current
- optim.initial_epochs=72
- optim.initial_milestones=[36, 48]
- optim.epochs=36
- optim.milestones=[18, 24]
methods:
- name: finetune
  params: {}
  label: Fine-tuning, voxel 0.04
  group: triplet
  overrides: []
  protocol: null
- name: kdf
  params: {}
  label: KDF, voxel 0.04
  group: triplet
  overrides: []
  protocol: null
backbones:
- name: minkloc3d
  params:
    voxel_size: 0.04
seeds:
- 0
tables:
- methods
- cost
- data
share_initial: true
reference: KDF, voxel 0.04
description: 'The regime at voxel 0.04 (against 0.03), fine-tuning and KDF, MinkLoc3D,
  seed 0: whether the 1.75x cheaper grid keeps step 1''s recall and levelled steps.
  Command: `clpr sweep sweeps/regime-voxel-coarse-synth.yaml --background --jobs 2`.

  '
claims:
- mR@1[KDF, voxel 0.04] >= mR@1[Fine-tuning, voxel 0.04]
- F[KDF, voxel 0.04] <= F[Fine-tuning, voxel 0.04]
