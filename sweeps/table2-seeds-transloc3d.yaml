# TransLoc3D through the continual protocol of Table II on the embedded benchmark: one seed, the
# demo schedule of the MinkLoc3D seeds table (10 + 3 x 3 epochs), bf16 where the CPU has it.
# Fine-tuning and KDF: the backbone through the continual protocol with its key pair (a training
# batch costs several times MinkLoc3D's on a CPU: docs/benchmarks.md#backbones); the other rows of
# the column are `table2-seeds-synth.yaml`'s, to add here where a GPU makes them affordable.
# Re-running the sweep resumes it; each record carries its cells' seconds (the cost table).
# batch.max 48: beside a PointNetVLAD sweep on the 24 GB machine (TransLoc3D keeps 61-203 MB per
# cloud for its backward pass, its NetVLAD input padded to the densest cloud; the batch stays at 16
# while batch-all has >= 30 % non-zero triplets).
name: table2-seeds-transloc3d
protocol: synth-4step
config: ../configs/demo.yaml
overrides: [precision=auto, batch.max=48]
methods:
  - {name: finetune, label: Fine-tuning}
  - {name: kdf, label: KDF}
backbones:
  - {name: transloc3d}
seeds: [0]
reference: KDF
tables: [methods, generalization, cost]  # cost: step-1 recall and minutes per cell
description: >
  TransLoc3D through the continual protocol (`small`, synth-4step): fine-tuning and KDF, seed 0, the
  demo schedule (10 + 3 x 3 epochs), with what each cell cost. Command:
  `clpr sweep sweeps/table2-seeds-transloc3d.yaml --background --jobs 2`.
