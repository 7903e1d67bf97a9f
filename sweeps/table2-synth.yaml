# Paper Table II on the embedded benchmark (preset small): every method, MinkLoc3D and
# PointNetVLAD, one seed. Cells of one backbone and loss kind share step 1.
# `clpr sweep table2-synth` (add `--backbone minkloc3d` to run one column).
name: table2-synth
protocol: synth-4step
config: ../configs/synth-small-minkloc3d.yaml
methods:
  - {name: finetune, label: Fine-tuning}
  - {name: lwf, label: LwF}
  - {name: ewc, label: EWC}
  - {name: incloud, label: InCloud}
  - {name: micl, label: MICL-T}
  - {name: kdf, label: KDF}
  - {name: ccl, label: CCL, group: contrastive}
  - {name: micl, params: {place: contrastive}, label: MICL-C, group: contrastive}
  - {name: kdf-c, label: KDF-C, group: contrastive}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
  - {name: pointnetvlad}
seeds: [0]
tables: [methods, generalization]
