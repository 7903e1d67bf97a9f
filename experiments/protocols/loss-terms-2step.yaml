# urban, then campus (the first two steps of synth-4step): the cheapest synth-4step prefix on which every method's
# continual terms run (experiments/loss_terms.py measures them in the first epoch of step 2).
name: loss-terms-2step
prepared: data/synth-small-prepared
environments:
  urban: {style: multi_session, train_positive_m: 10, train_negative_m: 50, test_m: 25}
  campus: {style: single_session, train_positive_m: 10, train_negative_m: 20, test_m: 10, time_window_s: 90}
steps:
  - {train: [urban], evaluate: [urban]}
  - {train: [campus], evaluate: [urban, campus]}
