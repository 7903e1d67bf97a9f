# Step 1 of synth-4step alone (urban trained and evaluated): for step-1 schedule studies, e.g.
# clpr train --protocol experiments/protocols/urban-only.yaml --config configs/synth-small-minkloc3d.yaml \
#     optim.initial_epochs=60 "optim.initial_milestones=[45]" --out runs/urban-e60
name: urban-only
prepared: data/synth-small-prepared
environments:
  urban: {style: multi_session, train_positive_m: 10, train_negative_m: 50, test_m: 25}
steps:
  - {train: [urban], evaluate: [urban]}
