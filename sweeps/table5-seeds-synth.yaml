# Paper Table V on the embedded benchmark with seeds: L_RKD, L_DKD and knowledge
# fusion added to "Base" (the place loss with the replay memory, paper-notes 9), on the demo
# schedule of sweeps/table2-seeds-synth.yaml. It reuses that sweep's runs:
# the last row is Table II's KDF and every cell starts from Table II's step 1 of its seed.
name: table5-seeds-synth
protocol: synth-4step
config: ../configs/demo.yaml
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
seeds: [0, 1, 2]
reuse_sweeps: [table2-seeds-synth]  # folders beside this one's: shared cells, step 1s
reference: Base + RKD + DKD + fusion (KDF)
tables: [methods]
description: >
  Table V (ablation of KDF's parts) on the demo schedule of table2-seeds-synth. Command:
  `clpr sweep sweeps/table5-seeds-synth.yaml --background --jobs 2`.
claims:
  - "mR@1[Base + RKD] >= mR@1[Base]"
  - "mR@1[Base + DKD] >= mR@1[Base]"
  - "mR@1[Base + RKD + DKD + fusion (KDF)] >= mR@1[Base + DKD + fusion]"
  - "mR@1[Base + RKD + DKD + fusion (KDF)] >= mR@1[Base]"
