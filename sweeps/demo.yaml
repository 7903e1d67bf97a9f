# The main job (`make demo`): fine-tuning and KDF on the synthetic 4-step protocol, MinkLoc3D,
# sharing step 1; ends with the report (runs/demo/report/report.html).
name: demo
protocol: synth-4step
config: ../configs/demo.yaml
methods:
  - {name: finetune, label: Fine-tuning}
  - {name: kdf, label: KDF}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0]
tables: [methods, generalization]
ledger: null  # the demo records nothing in results/
