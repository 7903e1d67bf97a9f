# Paper Table II on the real datasets (clpr prepare first, docs/data-formats.md): every method,
# the four backbones, one seed. Cells of one backbone and loss kind share step 1.
# `clpr sweep table2-real` (add `--backbone minkloc3d` to run one column).
name: table2-real
protocol: 4step
config: ../configs/paper.yaml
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
  - {name: minkloc3d}
  - {name: pointnetvlad}
  - {name: logg3d}
  - {name: transloc3d}
seeds: [0]
tables: [methods, generalization]
