# Paper Table II, PointNetVLAD column on the embedded benchmark, one seed, on a
# schedule whose step 1 has plateaued: 40 epochs (lr drop at 30), as measured for MinkLoc3D; the
# step-1 learning curve (eval.curve_every) is the evidence for PointNetVLAD.
# Later steps 8 epochs (drop at 6): the step-2 curves of a 12-epoch run (drop at 6) had levelled
# off by epoch 8 (fine-tuning campus 44.1 at 8, 44.4 at 10, 42.9 at 12; KDF 71.1 at 6, 71.4 at 8;
# the earlier curves), and the schedule is identical up to epoch 8, so 4 epochs per step were cut.
# Fine-tuning and KDF come first so that the key pair is measured first when the column is spread
# over sessions (re-run the same command to continue).
# The six triplet rows (the contrastive group needs its own 40-epoch step 1).
# batch.max 80 (configs: 113): two PointNetVLAD cells side by side on the 24 GB machine (bf16 keeps
# ~71 MiB per cloud for the backward pass, x 1.3 at the peak: ~7.5 GB per cell at 80).
name: table2-seeds-pointnetvlad
protocol: synth-4step
config: ../configs/synth-small-pointnetvlad.yaml
overrides:
  - optim.initial_epochs=40
  - optim.initial_milestones=[30]
  - optim.epochs=8
  - optim.milestones=[6]
  - batch.max=80
  - eval.curve_every=2
  - eval.curve_environments=current
methods:
  - {name: finetune, label: Fine-tuning}
  - {name: kdf, label: KDF}
  - {name: incloud, label: InCloud}
  - {name: lwf, label: LwF}
  - {name: ewc, label: EWC}
  - {name: micl, label: MICL-T}
backbones:
  - {name: pointnetvlad}
seeds: [0]
reference: KDF
tables: [methods, generalization]
