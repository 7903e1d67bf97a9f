# Paper Table V on the real datasets (clpr prepare first, docs/data-formats.md).
# Ablation of L_RKD, L_DKD and fusion on top of "Base" (memory replay, paper-notes 9).
name: table5-real
protocol: 4step
config: ../configs/paper.yaml
methods:
  - {name: finetune, params: {replay: true}, label: Base}
  - {name: kdf, params: {dkd: false, fusion: false}, label: Base + RKD}
  - {name: kdf, params: {rkd: false, fusion: false}, label: Base + DKD}
  - {name: kdf, params: {fusion: false}, label: Base + RKD + DKD}
  - {name: kdf, params: {rkd: false, dkd: false}, label: Base + fusion}
  - {name: kdf, params: {dkd: false}, label: Base + RKD + fusion}
  - {name: kdf, params: {rkd: false}, label: Base + DKD + fusion}
  - {name: kdf, label: Base + RKD + DKD + fusion (KDF)}
backbones:
  - {name: minkloc3d}
seeds: [0]
tables: [methods]
