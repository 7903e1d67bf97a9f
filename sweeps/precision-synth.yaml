# bf16 autocast against fp32 on the demo protocol (10 + 3 x 3 epochs, MinkLoc3D), fine-tuning and
# KDF, two seeds: is a bf16 run's recall matrix within the seed noise of fp32? Its records: docs/results.md.
# A bf16 cell has its own step 1 (a bf16 one), so bf16 and fp32 rows do not pair on weights;
# the fp32 rows are Table II's demo cells (copied from the ledger when their records are there).
name: precision-synth
protocol: synth-4step
config: ../configs/demo.yaml
methods:
  - {name: finetune, label: "Fine-tuning fp32", overrides: [precision=fp32]}
  - {name: kdf, label: "KDF fp32", overrides: [precision=fp32]}
  - {name: finetune, label: "Fine-tuning bf16", overrides: [precision=bf16]}
  - {name: kdf, label: "KDF bf16", overrides: [precision=bf16]}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0, 1]
reference: KDF fp32
tables: [methods, cost]
description: >
  bf16 autocast against fp32 on the demo schedule (MinkLoc3D, seeds 0 and 1): the bf16 rows
  train and evaluate under `precision: bf16`, the fp32 rows are the demo's cells.
  Command: `clpr sweep sweeps/precision-synth.yaml --background --jobs 2`.
claims:
  - "mR@1[KDF bf16] >= mR@1[KDF fp32]"
  - "mR@1[Fine-tuning bf16] >= mR@1[Fine-tuning fp32]"
  - "mR@1[KDF bf16] >= mR@1[Fine-tuning bf16]"
