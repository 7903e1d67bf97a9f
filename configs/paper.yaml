# The paper's training setting (Section IV): Adam lr 1e-4, weight decay 1e-3, 60 epochs per step,
# lr x 0.1 at epoch 30, batch 16 -> 256 (x1.4 when < 70 % of the hard triplets are non-zero),
# batch-hard triplet loss (margin 0.2), replay memory of 256 pairs. These are clpr's defaults.
protocol: 4step
