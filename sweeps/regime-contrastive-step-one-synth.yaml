# Does the regime's contrastive step 1 learn? In Table II (AMD EPYC, AVX-512) CCL's step 1, which
# CCL, MICL-C and KDF-C share, ended at or below the training-free floor of urban on seeds 1 and
# 2 and still rose over its last third on seed 2, so every claim on the contrastive rows read
# "not levelled". Its curve still climbed at 1e-3 when the rate first dropped (epoch 36) and
# flattened after. Rows: the regime's schedule (72 epochs, drops at 36 and 48), the first drop
# at 72 (108 epochs, drops at 72 and 90), and three times the rate (72 epochs). Step 1 alone
# (protocol synth-first-step), seeds 0-2, curves every 2 epochs. The hypothesis and its
# prediction are in docs/results.md ("The contrastive step 1"), registered before the first
# cell ran.
name: regime-contrastive-step-one-synth
protocol: synth-first-step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current]
methods:
  - {name: ccl, label: "CCL step 1, 72 (drops at 36, 48)"}
  - {name: ccl, label: "CCL step 1, 108 (drops at 72, 90)",
     overrides: [optim.initial_epochs=108, "optim.initial_milestones=[72, 90]"]}
  - {name: ccl, label: "CCL step 1, 72, rate 3e-3", overrides: [optim.lr=0.003]}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.04}}
seeds: [0, 1, 2]
order: row
reference: "CCL step 1, 72 (drops at 36, 48)"
tables: [methods, cost]
claims:
  - "mR@1[CCL step 1, 108 (drops at 72, 90)] >= mR@1[CCL step 1, 72 (drops at 36, 48)]"
  - "mR@1[CCL step 1, 72, rate 3e-3] >= mR@1[CCL step 1, 72 (drops at 36, 48)]"
description: >
  The regime's contrastive step 1 (CCL's, shared by CCL, MICL-C and KDF-C), MinkLoc3D, seeds
  0-2: the regime's schedule against a later first rate drop and a higher rate. Command:
  `clpr sweep sweeps/regime-contrastive-step-one-synth.yaml --background --jobs 2`.
