# Paper Table V on the embedded benchmark: ablation of L_RKD, L_DKD and knowledge fusion on top
# of "Base" (the place-recognition loss with the replay memory, paper-notes 9).
name: table5-synth
protocol: synth-4step
config: ../configs/synth-small-minkloc3d.yaml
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
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0]
tables: [methods]
