# Does the regime's contrastive step 1 level off with more epochs at the first rate? At 108
# epochs (drops at 72 and 90: regime-contrastive-step-one-synth) CCL's step 1 ended above urban's
# floor and above the regime's 72 epochs on every seed, but still rose over its last third on
# every seed. Rows: that 108-epoch step 1 (its records copied) and 144 epochs with the drops at
# 108 and 126. Step 1 alone (protocol synth-first-step), seeds 0-2, curves every 2 epochs. The
# prediction is in docs/results.md ("The contrastive step 1"), registered before the first cell
# ran.
name: regime-contrastive-step-one-long-synth
protocol: synth-first-step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current]
methods:
  - {name: ccl, label: "CCL step 1, 108 (drops at 72, 90)",
     overrides: [optim.initial_epochs=108, "optim.initial_milestones=[72, 90]"]}
  - {name: ccl, label: "CCL step 1, 144 (drops at 108, 126)",
     overrides: [optim.initial_epochs=144, "optim.initial_milestones=[108, 126]"]}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.04}}
seeds: [0, 1, 2]
reuse_sweeps: [regime-contrastive-step-one-synth]
order: row
reference: "CCL step 1, 108 (drops at 72, 90)"
tables: [methods, cost]
claims:
  - "mR@1[CCL step 1, 144 (drops at 108, 126)] >= mR@1[CCL step 1, 108 (drops at 72, 90)]"
description: >
  The regime's contrastive step 1 (CCL's, shared by CCL, MICL-C and KDF-C), MinkLoc3D, seeds
  0-2: 108 epochs against 144 with the rate drops moved alike. Command:
  `clpr sweep sweeps/regime-contrastive-step-one-long-synth.yaml --background --jobs 2`.
