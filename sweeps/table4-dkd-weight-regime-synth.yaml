# Does L_DKD's divergence matter when L_DKD is not a few per cent of the loss? In the regime's
# Table IV (table4-regime-synth) KL, JS and SKL end within the seed spread of each other, with
# L_DKD about 4 % of KDF's loss. Here L_DKD is the only distillation term (Base + DKD: no RKD, no
# fusion) at ten times the weight (lambda0 10), with each divergence, seeds 0-2, from the
# regime's step 1s. The hypothesis and its prediction are in docs/results.md ("Table IV in the
# regime: the divergence within the seed spread"), registered before the first cell ran.
name: table4-dkd-weight-regime-synth
protocol: synth-4step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current]
methods:
  - {name: kdf, params: {rkd: false, fusion: false, weight: 10.0, divergence: kl},
     label: "Base + DKD (KL), λ 10"}
  - {name: kdf, params: {rkd: false, fusion: false, weight: 10.0, divergence: js},
     label: "Base + DKD (JS), λ 10"}
  - {name: kdf, params: {rkd: false, fusion: false, weight: 10.0},
     label: "Base + DKD (SKL), λ 10"}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.04}}
seeds: [0, 1, 2]
order: row
reference: "Base + DKD (SKL), λ 10"
tables: [methods, cost, environments]
claims:
  - "mR@1[Base + DKD (SKL), λ 10] >= mR@1[Base + DKD (KL), λ 10]"
  - "mR@1[Base + DKD (SKL), λ 10] >= mR@1[Base + DKD (JS), λ 10]"
  - "F[Base + DKD (SKL), λ 10] <= F[Base + DKD (KL), λ 10]"
  - "F[Base + DKD (SKL), λ 10] <= F[Base + DKD (JS), λ 10]"
description: >
  L_DKD's divergence with L_DKD alone at ten times the weight, in the paper's regime, MinkLoc3D,
  seeds 0-2 (the hypothesis for Table IV's rows ending within the seed spread). Command:
  `clpr sweep sweeps/table4-dkd-weight-regime-synth.yaml --background --jobs 2`.
