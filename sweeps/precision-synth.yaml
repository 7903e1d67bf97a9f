# bf16 autocast against fp32 on the demo protocol (10 + 3 x 3 epochs, MinkLoc3D), fine-tuning and
# KDF, two seeds: is a bf16 run's recall matrix within the seed noise of fp32? Its records: docs/results.md.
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
tables: [methods]
