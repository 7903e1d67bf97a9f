# One step over both environments of tiny-2step: the joint-training upper bound, for tests.
name: tiny-joint
environments:
  urban: {style: multi_session, train_positive_m: 10, train_negative_m: 50, test_m: 25}
  campus: {style: single_session, train_positive_m: 10, train_negative_m: 20, test_m: 10, time_window_s: 90}
steps:
  - {train: [urban, campus], evaluate: [urban, campus]}
