# The paper's Table V (KDF's ablation) in its regime (configs/regime.yaml), MinkLoc3D, three
# seeds, one machine. Base is L_PR with the replay memory (docs/methods.md); a row with fusion
# trains exactly as the row without it and takes its steps (`steps_from`). KDF is Table II's
# (same definition: its record is copied, its step 1 reused from table2-regime-synth's folder).
# The claims are the paper's, registered before the first cell ran.
name: table5-regime-synth
protocol: synth-4step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current]
methods:
  - {name: finetune, params: {replay: true}, label: Base}
  - {name: kdf, params: {dkd: false, fusion: false}, label: Base + RKD}
  - {name: kdf, params: {rkd: false, fusion: false}, label: Base + DKD}
  - {name: kdf, params: {rkd: false, dkd: false}, label: Base + fusion}
  - {name: kdf, params: {fusion: false}, label: Base + RKD + DKD}
  - {name: kdf, params: {dkd: false}, label: Base + RKD + fusion}
  - {name: kdf, params: {rkd: false}, label: Base + DKD + fusion}
  - {name: kdf, label: KDF}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.04}}
seeds: [0, 1, 2]
reuse_sweeps: [table2-regime-synth]
order: row
reference: KDF
tables: [methods, cost, environments, data]
claims:
  - "mR@1[Base + RKD] >= mR@1[Base]"
  - "mR@1[Base + DKD] >= mR@1[Base]"
  - "mR@1[Base + fusion] >= mR@1[Base]"
  - "mR@1[Base + RKD + DKD] >= mR@1[Base + RKD]"
  - "mR@1[Base + RKD + DKD] >= mR@1[Base + DKD]"
  - "mR@1[Base + RKD + fusion] >= mR@1[Base + RKD]"
  - "mR@1[Base + RKD + fusion] >= mR@1[Base + fusion]"
  - "mR@1[Base + DKD + fusion] >= mR@1[Base + DKD]"
  - "mR@1[Base + DKD + fusion] >= mR@1[Base + fusion]"
  - "mR@1[KDF] >= mR@1[Base]"
  - "mR@1[KDF] >= mR@1[Base + RKD]"
  - "mR@1[KDF] >= mR@1[Base + DKD]"
  - "mR@1[KDF] >= mR@1[Base + fusion]"
  - "mR@1[KDF] >= mR@1[Base + RKD + DKD]"
  - "mR@1[KDF] >= mR@1[Base + RKD + fusion]"
  - "mR@1[KDF] >= mR@1[Base + DKD + fusion]"
description: >
  Table V in the paper's regime (preset `regime`, configs/regime.yaml), MinkLoc3D, seeds 0-2 on
  one machine. Command: `clpr sweep sweeps/table5-regime-synth.yaml --background --jobs 2`.
