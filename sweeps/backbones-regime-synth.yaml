# Every other backbone through the regime's protocol (configs/regime.yaml on preset `regime`):
# fine-tuning and KDF on PointNetVLAD, LoGG3D-Net and TransLoc3D, seed 0, curves of each step's
# own environment every 2 epochs. The paper's claims, registered before the first cell runs:
# KDF above fine-tuning on mR@1 and below it on F, on every backbone.
# Cost (`clpr train --config configs/regime.yaml method.name=kdf backbone.name=B --plan`, AMD
# EPYC with AVX-512, 2026-12-24, beside two sweep cells): 436 (PointNetVLAD), 669 (LoGG3D-Net)
# and 474 (TransLoc3D) ms per training cloud against MinkLoc3D's 4.3, i.e. about 17, 26 and 18
# thread-hours per KDF cell: beyond a 2-core session. A GPU session runs it
# (`PRESET=regime bash benchmarks/device/sweep.sh sweeps/backbones-regime-synth.yaml`), or
# sessions resume it cell by cell.
name: backbones-regime-synth
protocol: synth-4step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current]
methods:
  - {name: finetune, label: Fine-tuning}
  - {name: kdf, label: KDF}
backbones:
  - {name: pointnetvlad}
  - {name: logg3d}
  - {name: transloc3d}
seeds: [0]
order: row
reference: KDF
tables: [methods, cost, data]
claims:
  - "mR@1[KDF] >= mR@1[Fine-tuning]"
  - "F[KDF] <= F[Fine-tuning]"
description: >
  Fine-tuning and KDF on PointNetVLAD, LoGG3D-Net and TransLoc3D in the paper's regime (preset
  `regime`, configs/regime.yaml), seed 0. Command:
  `clpr sweep sweeps/backbones-regime-synth.yaml --background --jobs 2`.
