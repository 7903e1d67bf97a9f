# Is EWC below fine-tuning in the regime because its penalty is too stiff? EWC at λ = 100 (the
# Table II row), 10 and 1000 beside fine-tuning, seeds 0-2, the regime's schedule. The λ = 100
# and fine-tuning cells are Table II's (records copied); every cell starts from Table II's
# step 1 of its seed (its folders reused). The hypothesis and its prediction are in
# docs/results.md ("EWC below fine-tuning"), registered before the first cell ran.
name: ewc-weight-regime-synth
protocol: synth-4step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current]
methods:
  - {name: finetune, label: Fine-tuning}
  - {name: ewc, label: EWC}
  - {name: ewc, params: {weight: 10.0}, label: "EWC, λ 10"}
  - {name: ewc, params: {weight: 1000.0}, label: "EWC, λ 1000"}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.04}}
seeds: [0, 1, 2]
reuse_sweeps: [table2-regime-synth]
order: row
reference: Fine-tuning
tables: [methods, cost, environments]
description: >
  EWC's weight λ in the paper's regime (the hypothesis for the failing
  `mR@1[EWC] >= mR@1[Fine-tuning]` of the regime's Table II). Command:
  `clpr sweep sweeps/ewc-weight-regime-synth.yaml --background --jobs 2`.
claims:
  - "mR@1[EWC, λ 10] >= mR@1[Fine-tuning]"
  - "mR@1[EWC] >= mR@1[EWC, λ 1000]"
  - "mR@1[EWC, λ 10] >= mR@1[EWC]"
