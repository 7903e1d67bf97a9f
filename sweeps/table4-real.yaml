# Paper Table IV on the real datasets (clpr prepare first, docs/data-formats.md).
# KDF with symmetric KL, KL and Jensen-Shannon divergence.
name: table4-real
protocol: 4step
config: ../configs/paper.yaml
methods:
  - {name: kdf, params: {divergence: skl}, label: KDF (SKL)}
  - {name: kdf, params: {divergence: kl}, label: KDF (KL)}
  - {name: kdf, params: {divergence: js}, label: KDF (JS)}
backbones:
  - {name: minkloc3d}
seeds: [0]
tables: [methods]
