# Does L_RKD cost KDF recall beside L_DKD and fusion only because the suburb step has not levelled
# off? On the plateaued Table V the rows with replay still gain 2-5 points over the suburb step's
# last third (the memory is a quarter of a later step's data on `small`, 2 % in the paper), and
# L_RKD's loss there is in the new environment (suburb 65.7 and 63.5 for KDF against 67.5 and
# 66.8 for Base + DKD + fusion, seeds 0 and 2), not in the old ones. With the memory held to a
# tenth of each batch's pairs the suburb step levelled off for Base (replay-share-plateau-synth):
# the same for Base + DKD and Base + RKD + DKD, each with its fused twin (which takes its steps),
# seeds 0 and 1. Every cell starts from Table II's step 1 of its seed (the share is chosen after
# step 1, so step 1 is shared).
name: kdf-memory-share-plateau-synth
protocol: synth-4step
config: ../configs/synth-small-minkloc3d.yaml
overrides: [eval.curve_every=5, eval.curve_environments=current, optim.epochs=60,
            "optim.milestones=[30]", memory.share=0.1]
methods:
  - {name: kdf, params: {rkd: false, fusion: false}, label: "Base + DKD, share 0.1"}
  - {name: kdf, params: {fusion: false}, label: "Base + RKD + DKD, share 0.1"}
  - {name: kdf, params: {rkd: false}, label: "Base + DKD + fusion, share 0.1"}
  - {name: kdf, label: "KDF, share 0.1"}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0, 1]
# plateau-step-ones: seed 0's step 1 as its records continued from it (trained
# by code before ebbc8cd, which rounds otherwise; sweeps/plateau-step-ones.sh makes it)
reuse_sweeps: [table2-plateau-synth, table5-plateau-synth, plateau-step-ones]  # step 1s
order: seed  # a seed's four rows before the next seed: each seed answers the test as it finishes
reference: "KDF, share 0.1"
tables: [methods, cost, environments]
description: >
  KDF's L_RKD beside L_DKD and fusion with the replay memory held to a tenth of each batch's
  pairs, so that the suburb step levels off (the hypothesis for the failing
  `mR@1[Base + RKD + DKD + fusion (KDF)] >= mR@1[Base + DKD + fusion]`). Command:
  `clpr sweep sweeps/kdf-memory-share-plateau-synth.yaml --background --jobs 2`.
claims:
  - "mR@1[KDF, share 0.1] >= mR@1[Base + DKD + fusion, share 0.1]"
  - "mR@1[Base + RKD + DKD, share 0.1] >= mR@1[Base + DKD, share 0.1]"
