# Paper Table II, MinkLoc3D column on the long schedule (40 + 3 x 12 epochs, configs/
# synth-small-minkloc3d.yaml: step 1 plateaued at 40, later steps levelled off by 12), one seed,
# with the faithful methods: the long-schedule column measured before them is stale.
# Beside the three-seed demo-schedule table it says which orderings are the short schedule's.
# Learning curves every 2 epochs of the step's own environment (step ends: every environment).
# Key rows first (fine-tuning, KDF, InCloud), then the contrastive group (its own step 1).
name: table2-long-minkloc3d
protocol: synth-4step
config: ../configs/synth-small-minkloc3d.yaml
overrides:
  - eval.curve_every=2
  - eval.curve_environments=current
methods:
  - {name: finetune, label: Fine-tuning}
  - {name: kdf, label: KDF}
  - {name: incloud, label: InCloud}
  - {name: lwf, label: LwF}
  - {name: ewc, label: EWC}
  - {name: micl, label: MICL-T}
  - {name: ccl, label: CCL, group: contrastive}
  - {name: micl, params: {place: contrastive}, label: MICL-C, group: contrastive}
  - {name: kdf-c, label: KDF-C, group: contrastive}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0]
reference: KDF
tables: [methods, generalization]
