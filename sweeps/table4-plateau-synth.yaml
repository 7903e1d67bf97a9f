# Paper Table IV on the embedded benchmark with seeds, on the plateaued schedule of
# sweeps/table2-plateau-synth.yaml: KDF's distribution distillation with the symmetric KL of the
# paper, KL and Jensen-Shannon divergence, nothing else changed. The SKL row is Table II's KDF
# (its records are copied: the same cells) and every cell starts from Table II's step 1 of its
# seed, so the paired differences pair across the tables. Seed 1 first (its step 1 is
# `table2-plateau-synth-seed1`'s: `--reuse-from`), then seed 2 (today's code trains its step 1
# again bit for bit), then seed 0 (its step 1 is made by sweeps/plateau-step-ones.sh).
name: table4-plateau-synth
protocol: synth-4step
config: ../configs/synth-small-minkloc3d.yaml
overrides: [eval.curve_every=5, eval.curve_environments=current, optim.epochs=60,
            "optim.milestones=[30]"]
methods:
  - {name: kdf, params: {divergence: kl}, label: KDF (KL)}
  - {name: kdf, params: {divergence: js}, label: KDF (JS)}
  - {name: kdf, label: KDF (SKL)}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [1, 2, 0]
reuse_sweeps: [table2-plateau-synth, plateau-step-ones]  # folders beside this one's: step 1s
reference: KDF (SKL)
tables: [methods, cost, environments]
description: >
  Table IV (the divergence of L_DKD) on the plateaued schedule of table2-plateau-synth.
  Command: `clpr sweep sweeps/table4-plateau-synth.yaml --background --jobs 2`.
claims:
  - "mR@1[KDF (SKL)] >= mR@1[KDF (KL)]"
  - "mR@1[KDF (SKL)] >= mR@1[KDF (JS)]"
  - "F[KDF (SKL)] <= F[KDF (KL)]"
  - "F[KDF (SKL)] <= F[KDF (JS)]"
