# Is KDF's loss of urban at the regime's third step the memory's dilution? Under InCloud's rule
# (memory items are ordinary items of a step) KDF holds urban through step 2, whose memory is all
# urban, and loses it at step 3, whose memory urban and campus share. KDF with twice the memory
# (64 pairs) puts about as many urban pairs in step 3's memory as step 2 had. Fine-tuning and
# KDF are Table II's cells (records copied). The hypothesis and its prediction are in
# docs/results.md ("Where KDF forgets in the regime"), registered before the first cell ran.
name: kdf-memory-size-regime-synth
protocol: synth-4step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current]
methods:
  - {name: finetune, label: Fine-tuning}
  - {name: kdf, label: KDF}
  - {name: kdf, overrides: [memory.pairs=64], label: "KDF, 64 pairs"}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.04}}
seeds: [0, 1, 2]
reuse_sweeps: [table2-regime-synth]
order: row
reference: KDF
tables: [methods, cost, environments]
description: >
  KDF with twice the regime's replay memory (the hypothesis for KDF's forgetting in the regime's
  Table II: `F[KDF] <= 0.17 * F[Fine-tuning]` and `mR@1[KDF] >= mR@1[Joint] - 3` fail on every
  seed). Command: `clpr sweep sweeps/kdf-memory-size-regime-synth.yaml --background --jobs 2`.
claims:
  - "F[KDF, 64 pairs] <= F[KDF]"
  - "mR@1[KDF, 64 pairs] >= mR@1[KDF]"
