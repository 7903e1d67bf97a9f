# Paper Table II, TransLoc3D column on the embedded benchmark: one seed, the
# demo schedule of the MinkLoc3D seeds table (10 + 3 x 3 epochs), bf16 where the CPU has it.
# Fine-tuning and KDF come first so that the key pair is measured first when the column is spread
# over sessions (`clpr sweep ... --reuse-from` resumes it; each record carries its cells' seconds).
# batch.max 48: beside a PointNetVLAD sweep on the 24 GB machine (TransLoc3D keeps 61-203 MB per
# cloud for its backward pass, its NetVLAD input padded to the densest cloud; the batch stays at 16
# while batch-all has >= 30 % non-zero triplets). Each record carries its cells' seconds.
name: table2-seeds-transloc3d
protocol: synth-4step
config: ../configs/demo.yaml
overrides: [precision=auto, batch.max=48]
methods:
  - {name: finetune, label: Fine-tuning}
  - {name: kdf, label: KDF}
  - {name: incloud, label: InCloud}
  - {name: lwf, label: LwF}
  - {name: ewc, label: EWC}
  - {name: micl, label: MICL-T}
  - {name: ccl, label: CCL, group: contrastive}
  - {name: micl, params: {place: contrastive}, label: MICL-C, group: contrastive}
  - {name: kdf-c, label: KDF-C, group: contrastive}
backbones:
  - {name: transloc3d}
seeds: [0]
reference: KDF
tables: [methods, generalization, cost]  # cost: step-1 recall and minutes per cell
