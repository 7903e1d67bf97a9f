# Beyond KDF on the plateaued schedule of sweeps/table2-plateau-synth.yaml (step 1 of 40 epochs,
# later steps of 60 with the rate drop at 30), seeds 0-2, against KDF on the same step 1s: the
# memory policies (loss-aware: KDF+'s sampling; coverage: LifelongPR's selection), KDF+'s
# rehearsal enhancement, both together (the KDF+ configuration), and fusion at a constant
# descriptor size (kdf-compact). KDF is Table II's KDF (its records are copied) and every cell
# starts from Table II's step 1 of its seed, so seeds pair across the tables. Rows in the order of
# the comparisons they decide, each row's seeds before the next row (order: row).
name: beyond-kdf-plateau-synth
protocol: synth-4step
config: ../configs/synth-small-minkloc3d.yaml
overrides: [eval.curve_every=5, eval.curve_environments=current, optim.epochs=60,
            "optim.milestones=[30]"]
methods:
  - {name: kdf, label: KDF}
  - {name: kdf-plus, overrides: [memory.policy=loss_aware], label: KDF+ (loss-aware + rehearsal)}
  - {name: kdf-compact, label: KDF compact fusion}
  - {name: kdf, overrides: [memory.policy=coverage], label: KDF + coverage memory}
  - {name: kdf, overrides: [memory.policy=loss_aware], label: KDF + loss-aware memory}
  - {name: kdf-plus, label: KDF + rehearsal}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0, 1, 2]
order: row
# folders beside this one's holding step 1s of seeds 0-2 (Table IV's cells trained from them)
reuse_sweeps: [table2-plateau-synth, plateau-step-ones, table4-plateau-synth, table4-plateau-synth-seed0]
reference: KDF
tables: [methods, cost, environments]
description: >
  Beyond KDF (KDF+, its memory policy and rehearsal apart, LifelongPR's coverage memory, compact
  fusion) on the plateaued schedule of table2-plateau-synth, MinkLoc3D, seeds 0-2.
  Command: `clpr sweep sweeps/beyond-kdf-plateau-synth.yaml --background --jobs 2`.
claims:
  - "mR@1[KDF+ (loss-aware + rehearsal)] >= mR@1[KDF]"
  - "F[KDF+ (loss-aware + rehearsal)] <= F[KDF]"
  - "mR@1[KDF] >= mR@1[KDF compact fusion]"
