name: joint
description: >
  Joint training on the real datasets (upper bound): Oxford, DCC, Riverside and In-house at once.
prepared: data/real-prepared
environments:
  oxford: {style: multi_session, train_positive_m: 10, train_negative_m: 50, test_m: 25}
  dcc: {style: single_session, train_positive_m: 10, train_negative_m: 20, test_m: 10, time_window_s: 90}
  riverside: {style: single_session, train_positive_m: 10, train_negative_m: 20, test_m: 10, time_window_s: 90}
  inhouse: {style: multi_session, train_positive_m: 10, train_negative_m: 50, test_m: 25,
            eval_sets: [business, residential, university]}
steps:
  - {train: [oxford, dcc, riverside, inhouse], evaluate: [oxford, dcc, riverside, inhouse]}
