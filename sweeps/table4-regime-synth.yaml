# The paper's Table IV (the distribution distillation's divergence) in its regime
# (configs/regime.yaml), MinkLoc3D, three seeds, one machine. KDF (SKL) is Table II's KDF (its
# record is copied, step 1s reused from table2-regime-synth's folder). The claims are the
# paper's, registered before the first cell ran.
name: table4-regime-synth
protocol: synth-4step
config: ../configs/regime.yaml
overrides: [eval.curve_every=2, eval.curve_environments=current]
methods:
  - {name: kdf, params: {divergence: kl}, label: KDF (KL)}
  - {name: kdf, params: {divergence: js}, label: KDF (JS)}
  - {name: kdf, label: KDF (SKL)}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.04}}
seeds: [0, 1, 2]
reuse_sweeps: [table2-regime-synth]
order: row
reference: KDF (SKL)
tables: [methods, cost, environments, data]
claims:
  - "mR@1[KDF (SKL)] >= mR@1[KDF (KL)]"
  - "mR@1[KDF (SKL)] >= mR@1[KDF (JS)]"
  - "F[KDF (SKL)] <= F[KDF (KL)]"
  - "F[KDF (SKL)] <= F[KDF (JS)]"
description: >
  Table IV in the paper's regime (preset `regime`, configs/regime.yaml), MinkLoc3D, seeds 0-2
  on one machine. Command: `clpr sweep sweeps/table4-regime-synth.yaml --background --jobs 2`.
