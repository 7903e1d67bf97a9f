# Paper Table II on the embedded benchmark with seeds (issue 16): every method on MinkLoc3D,
# seeds 0, 1, 2, on the demo schedule (10 + 3 x 3 epochs; what it trades against the measured
# 40 + 3 x 12: docs/benchmarks.md). Cells of one seed and loss kind share step 1, so seeds pair;
# the paired differences are to KDF. The joint bound: sweeps/joint-seeds-synth.yaml.
name: table2-seeds-synth
protocol: synth-4step
config: ../configs/demo.yaml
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
seeds: [0, 1, 2]
reference: KDF
tables: [methods, generalization]
