# Paper Table II, triplet group only, on the embedded benchmark (preset small), one seed: the
# sweep whose recorded cells are in docs/results.md. Cells of one backbone share
# step 1. `clpr sweep table2-synth-triplet --backbone minkloc3d`.
name: table2-synth-triplet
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
tables: [methods, generalization]
