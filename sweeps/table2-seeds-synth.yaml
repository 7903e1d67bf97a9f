# Paper Table II on the embedded benchmark with seeds: every method on MinkLoc3D,
# seeds 0, 1, 2, on the demo schedule (10 + 3 x 3 epochs; what it trades against the measured
# 40 + 3 x 12: sweeps/table2-long-minkloc3d.yaml). Cells of one seed and loss kind share step 1, so seeds pair;
# the paired differences are to KDF. Joint training, the upper bound, learns every environment at
# once for step 1's 10 epochs, so each environment gets at least as many epochs as in the
# continual protocol (10 for the first, 3 for the others).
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
  - {name: joint, protocol: synth-joint, label: Joint}
  - {name: ccl, label: CCL, group: contrastive}
  - {name: micl, params: {place: contrastive}, label: MICL-C, group: contrastive}
  - {name: kdf-c, label: KDF-C, group: contrastive}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0, 1, 2]
reference: KDF
tables: [methods, generalization]
description: >
  Table II on the embedded benchmark (`small`, synth-4step), MinkLoc3D, demo schedule
  (10 + 3 x 3 epochs: step 1 has not plateaued). Command:
  `clpr sweep sweeps/table2-seeds-synth.yaml --background --jobs 2`.
claims:
  - "F[KDF] <= 0.17 * F[Fine-tuning]"
  - "mR@1[KDF] >= mR@1[Joint] - 3"
  - "mR@1[KDF] >= mR@1[InCloud]"
  - "mR@1[KDF] >= mR@1[MICL-T]"
  - "mR@1[LwF] >= mR@1[Fine-tuning]"
  - "mR@1[EWC] >= mR@1[Fine-tuning]"
  - "mR@1[KDF-C] >= mR@1[CCL]"
  - "mR@1[KDF-C] >= mR@1[MICL-C]"
