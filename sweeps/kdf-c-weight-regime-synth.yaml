# Is KDF-C's distillation too weak beside its contrastive loss? In Table II in the regime KDF-C
# ends below CCL and MICL-C on every seed, its urban near a third of CCL's; in step 2 its L_RKD
# and L_DKD average 0.07 and 0.02 beside a contrastive place loss of 3.07, where KDF's are 0.09
# and 0.01 beside a triplet loss of 0.16. lambda0 = 1 was set for the triplet loss's scale.
# "KDF-C, λ 20" sets lambda0 to 20, which makes KDF-C's distillation about as large against its
# loss as KDF's. CCL and KDF-C are Table II's cells (records copied, step 1s reused). The
# hypothesis and its prediction are in docs/results.md ("KDF-C against CCL and MICL-C"),
# registered before the first cell ran.
name: kdf-c-weight-regime-synth
protocol: synth-4step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current]
methods:
  - {name: ccl, label: CCL}
  - {name: kdf-c, label: KDF-C}
  - {name: kdf-c, params: {weight: 20.0}, label: "KDF-C, λ 20"}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.04}}
seeds: [0, 1, 2]
reuse_sweeps: [table2-regime-synth]
order: row
reference: "KDF-C, λ 20"
tables: [methods, cost, environments]
description: >
  KDF-C with twenty times the distillation weight beside Table II's CCL and KDF-C, the test of
  whether KDF-C's distillation is too weak against the contrastive loss. Command:
  `clpr sweep sweeps/kdf-c-weight-regime-synth.yaml --background --jobs 2`.
claims:
  - "mR@1[KDF-C, λ 20] >= mR@1[KDF-C]"
  - "mR@1[KDF-C, λ 20] >= mR@1[CCL]"
