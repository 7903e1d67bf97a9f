# The cheapest continual protocol for tests: urban, then campus; unseen evaluated at the end.
name: tiny-2step
environments:
  urban: {style: multi_session, train_positive_m: 10, train_negative_m: 50, test_m: 25}
  campus: {style: single_session, train_positive_m: 10, train_negative_m: 20, test_m: 10, time_window_s: 90}
  unseen: {style: single_session, test_m: 3, time_window_s: 30}
steps:
  - {train: [urban], evaluate: [urban]}
  - {train: [campus], evaluate: [urban, campus, unseen]}
