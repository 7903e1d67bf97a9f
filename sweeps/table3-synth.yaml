# Paper Table III on the embedded benchmark: Recall@1 on the unseen (KITTI-like) environment
# after the 4 steps. The same cells as table2-synth (same folder names), so after
# `clpr sweep table2-synth` this only renders: `clpr sweep table3-synth --out runs/sweeps/table2-synth`.
name: table3-synth
protocol: synth-4step
config: ../configs/synth-small-minkloc3d.yaml
methods:
  - {name: finetune, label: Fine-tuning}
  - {name: lwf, label: LwF}
  - {name: ewc, label: EWC}
  - {name: incloud, label: InCloud}
  - {name: micl, label: MICL-T}
  - {name: kdf, label: KDF}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
  - {name: pointnetvlad}
seeds: [0]
tables: [generalization]
