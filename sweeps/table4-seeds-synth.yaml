# Paper Table IV on the embedded benchmark with seeds: KDF's distribution distillation
# with symmetric KL, KL and Jensen-Shannon divergence, on the demo schedule of
# sweeps/table2-seeds-synth.yaml. It reuses that sweep's runs: the SKL row
# is Table II's KDF (the same runs) and every cell starts from Table II's step 1 of its seed, so
# the paired differences pair across the tables.
name: table4-seeds-synth
protocol: synth-4step
config: ../configs/demo.yaml
methods:
  - {name: kdf, params: {divergence: kl}, label: KDF (KL)}
  - {name: kdf, params: {divergence: js}, label: KDF (JS)}
  - {name: kdf, params: {divergence: skl}, label: KDF (SKL)}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0, 1, 2]
reuse_sweeps: [table2-seeds-synth]  # folders beside this one's: shared cells, step 1s
reference: KDF (SKL)
tables: [methods]
