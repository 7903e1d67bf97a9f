name: synth-first-step
description: >
  The first step of the embedded benchmark's 4-step protocol alone (urban, evaluated on urban):
  a first step's learning curve under settings the continual cells do not share (e.g. another
  voxel size), at the cost of one step.
prepared: data/synth-small-prepared
environments:
  urban: {style: multi_session, train_positive_m: 10, train_negative_m: 50, test_m: 25}
steps:
  - {train: [urban], evaluate: [urban]}
