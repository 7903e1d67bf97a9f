# The paper's Table II in its regime (configs/regime.yaml on preset `regime`: memory and final
# batch the paper's share of an environment, every step's schedule from the regime's learning
# curves, sweeps/regime-schedule-synth.yaml), MinkLoc3D, three seeds, one machine. Each method
# keeps its own code's batch rule; "KDF, MICL's batches" is KDF with MICL's (half of every
# batch's pairs from the memory). Joint training, the upper bound, learns every environment at
# once for 72 epochs (rate x0.1 at 36 and 48), as long as step 1. Curves of each step's own
# environment every 2 epochs: every cell shows whether its steps levelled off, and a claim
# resting on a cell that did not reads "not levelled". The claims are the paper's, registered
# before the first cell ran.
name: table2-regime-synth
protocol: synth-4step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current]
methods:
  - {name: finetune, label: Fine-tuning}
  - {name: kdf, label: KDF}
  - {name: joint, protocol: synth-joint, label: Joint}  # step 1's schedule: 72 epochs
  - {name: incloud, label: InCloud}
  - {name: micl, label: MICL-T}
  - {name: lwf, label: LwF}
  - {name: ewc, label: EWC}
  - {name: kdf, overrides: [memory.share=0.5], label: "KDF, MICL's batches"}
  - {name: ccl, label: CCL, group: contrastive}
  - {name: micl, params: {place: contrastive}, label: MICL-C, group: contrastive}
  - {name: kdf-c, label: KDF-C, group: contrastive}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.04}}
seeds: [0, 1, 2]
order: row
reference: KDF
tables: [methods, generalization, cost, environments, data]
claims:
  - "mR@1[KDF] >= mR@1[Fine-tuning]"
  - "mR@1[KDF] >= mR@1[LwF]"
  - "mR@1[KDF] >= mR@1[EWC]"
  - "mR@1[KDF] >= mR@1[InCloud]"
  - "mR@1[KDF] >= mR@1[MICL-T]"
  - "F[KDF] <= F[Fine-tuning]"
  - "F[KDF] <= F[LwF]"
  - "F[KDF] <= F[EWC]"
  - "F[KDF] <= F[InCloud]"
  - "F[KDF] <= F[MICL-T]"
  - "F[KDF] <= 0.17 * F[Fine-tuning]"
  - "mR@1[KDF] >= mR@1[InCloud] + 5.5"
  - "mR@1[LwF] >= mR@1[Fine-tuning]"
  - "mR@1[EWC] >= mR@1[Fine-tuning]"
  - "mR@1[Joint] >= mR@1[Fine-tuning]"
  - "mR@1[Joint] >= mR@1[LwF]"
  - "mR@1[Joint] >= mR@1[EWC]"
  - "mR@1[Joint] >= mR@1[InCloud]"
  - "mR@1[Joint] >= mR@1[MICL-T]"
  - "mR@1[Joint] >= mR@1[KDF]"
  - "mR@1[Joint] >= mR@1[CCL]"
  - "mR@1[Joint] >= mR@1[MICL-C]"
  - "mR@1[Joint] >= mR@1[KDF-C]"
  - "mR@1[KDF] >= mR@1[Joint] - 3"
  - "mR@1[KDF] <= mR@1[Joint] + 3"
  - "mR@1[KDF-C] >= mR@1[CCL]"
  - "mR@1[KDF-C] >= mR@1[MICL-C]"
  - "mR@1[KDF] >= mR@1[KDF, MICL's batches]"
description: >
  Table II in the paper's regime (preset `regime`, configs/regime.yaml), MinkLoc3D, seeds 0-2 on
  one machine; joint training 72 epochs over every environment. Command:
  `clpr sweep sweeps/table2-regime-synth.yaml --background --jobs 2`.
