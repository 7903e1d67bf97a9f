# Paper Table II, triplet group, PointNetVLAD column on the embedded benchmark with a CPU-sized
# schedule (configs/synth-small-pointnetvlad.yaml): ~4.1 h of epochs on the 2-core machine
# (measured 2026-12-13; its cells go to the results ledger when run).
# `clpr sweep table2-synth-pointnetvlad --out runs/sweeps/t2-pnv`
name: table2-synth-pointnetvlad
protocol: synth-4step
config: ../configs/synth-small-pointnetvlad.yaml
methods:
  - {name: finetune, label: Fine-tuning}
  - {name: lwf, label: LwF}
  - {name: ewc, label: EWC}
  - {name: incloud, label: InCloud}
  - {name: micl, label: MICL-T}
  - {name: kdf, label: KDF}
backbones:
  - {name: pointnetvlad}
seeds: [0]
tables: [methods, generalization]
