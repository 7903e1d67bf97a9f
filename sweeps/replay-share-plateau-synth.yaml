# Does replay slow the new environment because the memory is a quarter of each step's data? With
# memory items as ordinary items (InCloud's rule), the 64 stored pairs (128 clouds) are about a
# quarter of a later step's ~510 items on `small`; the paper's 256 pairs beside Oxford's ~21.7 k
# training scans are about 2 %. Base (Table V's row) beside Base with the memory held to a tenth
# of each batch's pairs (an epoch is then one pass over the new environment), plateaued schedule,
# seeds 0 and 1. It reuses table5-plateau-synth's runs: the Base cells are
# Table V's and every cell starts from Table II's step 1 of its seed (the share is chosen after
# step 1, so step 1 is shared).
name: replay-share-plateau-synth
protocol: synth-4step
config: ../configs/synth-small-minkloc3d.yaml
overrides: [eval.curve_every=5, eval.curve_environments=current, optim.epochs=60,
            "optim.milestones=[30]"]
methods:
  - {name: finetune, params: {replay: true}, label: Base}
  - {name: finetune, params: {replay: true}, overrides: [memory.share=0.1],
     label: "Base, memory share 0.1"}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0, 1]
# plateau-step-ones: seed 0's step 1 as its records continued from it (trained
# by code before ebbc8cd, which rounds otherwise; sweeps/plateau-step-ones.sh makes it)
reuse_sweeps: [table5-plateau-synth, plateau-step-ones]  # folders beside this one's: shared cells, step 1s
order: row  # each row's seeds before the next row
reference: Base
tables: [methods, cost, environments]
description: >
  The replay memory's share of a batch on the plateaued schedule (the hypothesis for Base's
  suburb step not levelling off at 60 epochs where fine-tuning's does). Command:
  `clpr sweep sweeps/replay-share-plateau-synth.yaml --background --jobs 2`.
