# Is KDF-C's place in the regime's contrastive group its batch rule? CCL and MICL-C draw half of
# every batch's pairs from the memory; KDF-C, like KDF, keeps InCloud's rule (memory items are
# ordinary items of a step). "KDF-C, MICL's batches" is KDF-C with MICL's rule
# (`memory.share=0.5`, as Table II's "KDF, MICL's batches"). CCL, MICL-C and KDF-C are Table
# II's cells (records copied, step 1s reused). The prediction is in docs/results.md ("KDF-C
# against CCL and MICL-C"), registered before the first cell ran.
name: kdf-c-batches-regime-synth
protocol: synth-4step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current]
methods:
  - {name: ccl, label: CCL}
  - {name: micl, params: {place: contrastive}, label: MICL-C}
  - {name: kdf-c, label: KDF-C}
  - {name: kdf-c, overrides: [memory.share=0.5], label: "KDF-C, MICL's batches"}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.04}}
seeds: [0, 1, 2]
reuse_sweeps: [table2-regime-synth]
order: row
reference: "KDF-C, MICL's batches"
tables: [methods, cost, environments]
description: >
  KDF-C with MICL's batch rule (half of every batch's pairs from the memory) beside Table II's
  contrastive rows, the test of KDF-C's place in the regime's contrastive group. Command:
  `clpr sweep sweeps/kdf-c-batches-regime-synth.yaml --background --jobs 2`.
claims:
  - "mR@1[KDF-C, MICL's batches] >= mR@1[CCL]"
  - "mR@1[KDF-C, MICL's batches] >= mR@1[MICL-C]"
  - "mR@1[KDF-C, MICL's batches] >= mR@1[KDF-C]"
