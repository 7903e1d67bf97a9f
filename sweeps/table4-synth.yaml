# Paper Table IV on the embedded benchmark: KDF's distribution distillation with symmetric KL,
# KL and Jensen-Shannon divergence.
name: table4-synth
protocol: synth-4step
config: ../configs/synth-small-minkloc3d.yaml
methods:
  - {name: kdf, params: {divergence: skl}, label: KDF (SKL)}
  - {name: kdf, params: {divergence: kl}, label: KDF (KL)}
  - {name: kdf, params: {divergence: js}, label: KDF (JS)}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0]
tables: [methods]
