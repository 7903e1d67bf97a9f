# The regime (configs/regime.yaml: step 1 of 72 epochs, later steps of 36, drops at 1/2 and 2/3)
# at voxel 0.04 instead of 0.03, MinkLoc3D, seed 0, curves of each step's own environment every
# 2 epochs. A training cloud costs 4.3 ms at 0.04 against 7.5 at 0.03
# (benchmarks/regime_step_cost.py): a three-seed Table II would take ~260 thread-minutes instead
# of ~450, one session on 2 cores. Registered before its cells ran:
# * claim: step 1's urban Recall@1 ends within 2 points of 0.03's (83.2, regime-step-one-synth's
#   "Step 1, 72"), and every step of both rows levels off (<= 1 point over its last third) far
#   above the training-free floor (`clpr baseline`); then the regime's voxel becomes 0.04;
# * hypothesis if it fails: at 0.04 a normalised cloud keeps too few distinct voxels (fewer than
#   0.03's ~1300 of 4096) for MinkLoc3D's local features to separate places;
# * the in-sweep claims below (KDF above fine-tuning) are the paper's, tested on one seed only.
name: regime-voxel-coarse-synth
protocol: synth-4step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current, optim.initial_epochs=72,
            "optim.initial_milestones=[36, 48]", optim.epochs=36, "optim.milestones=[18, 24]"]
methods:
  - {name: finetune, label: "Fine-tuning, voxel 0.04"}
  - {name: kdf, label: "KDF, voxel 0.04"}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.04}}
seeds: [0]
reference: "KDF, voxel 0.04"
tables: [methods, cost, data]
claims:
  - "mR@1[KDF, voxel 0.04] >= mR@1[Fine-tuning, voxel 0.04]"
  - "F[KDF, voxel 0.04] <= F[Fine-tuning, voxel 0.04]"
description: >
  The regime at voxel 0.04 (against 0.03), fine-tuning and KDF, MinkLoc3D, seed 0: whether the
  1.75x cheaper grid keeps step 1's recall and levelled steps. Command:
  `clpr sweep sweeps/regime-voxel-coarse-synth.yaml --background --jobs 2`.
