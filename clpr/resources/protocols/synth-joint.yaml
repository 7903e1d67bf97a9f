name: synth-joint
description: >
  Joint training, the upper bound of the 4-step comparison: all four training environments of the
  embedded benchmark learnt at once in a single step (run it with method.name=joint).
prepared: data/synth-small-prepared
environments:
  urban: {style: multi_session, train_positive_m: 10, train_negative_m: 50, test_m: 25}
  campus: {style: single_session, train_positive_m: 10, train_negative_m: 20, test_m: 10, time_window_s: 90}
  riverside: {style: single_session, train_positive_m: 10, train_negative_m: 20, test_m: 10, time_window_s: 90}
  suburb: {style: multi_session, train_positive_m: 10, train_negative_m: 50, test_m: 25}
  unseen: {style: single_session, test_m: 3, time_window_s: 30}
steps:
  - {train: [urban, campus, riverside, suburb], evaluate: [urban, campus, riverside, suburb, unseen]}
