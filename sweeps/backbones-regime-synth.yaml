# Every other backbone through the regime's protocol (configs/regime.yaml on preset `regime`):
# fine-tuning and KDF on TransLoc3D, LoGG3D-Net and PointNetVLAD (cheapest first, so a sweep
# resumed session by session records them in that order), seed 0, curves of each step's own
# environment every 2 epochs. The paper's claims, registered before the first cell runs:
# KDF above fine-tuning on mR@1 and below it on F, on every backbone.
# The sparse backbones take the regime's voxel (0.04, MinkLoc3D's in configs/regime.yaml) and
# every cell `precision=auto` (bf16 where the CPU has it natively). Cost per training cloud of
# KDF (`clpr train --config configs/regime.yaml method.name=kdf backbone.name=B --plan`, AMD
# EPYC with AVX-512 and AVX512-BF16, 2026-12-25, one thread beside two sweep cells): TransLoc3D
# 107 ms fp32 / 39 bf16, LoGG3D-Net 98 / 78, PointNetVLAD 429 / 199 (4096 points, no voxel),
# against 312 ms for LoGG3D-Net at its default voxel 0.01 in fp32. A fine-tuning and KDF pair
# trains about 253k clouds, so about 3, 5.5 and 14 thread-hours in bf16: several 2-core
# sessions, resumed cell by cell, or one GPU session
# (`PRESET=regime bash benchmarks/device/sweep.sh sweeps/backbones-regime-synth.yaml`).
name: backbones-regime-synth
protocol: synth-4step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current, precision=auto]
methods:
  - {name: finetune, label: Fine-tuning}
  - {name: kdf, label: KDF}
backbones:
  - {name: transloc3d, params: {voxel_size: 0.04}}
  - {name: logg3d, params: {voxel_size: 0.04}}
  - {name: pointnetvlad}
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
