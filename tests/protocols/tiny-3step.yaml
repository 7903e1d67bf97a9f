# tiny-2step and then riverside: what extending a finished tiny-2step run with riverside must equal.
name: tiny-3step
environments:
  urban: {style: multi_session, train_positive_m: 10, train_negative_m: 50, test_m: 25}
  campus: {style: single_session, train_positive_m: 10, train_negative_m: 20, test_m: 10, time_window_s: 90}
  unseen: {style: single_session, test_m: 3, time_window_s: 30}
  riverside: {style: single_session, train_positive_m: 10, train_negative_m: 20, test_m: 10, time_window_s: 90}
steps:
  - {train: [urban], evaluate: [urban]}
  - {train: [campus], evaluate: [urban, campus, unseen]}
  - {train: [riverside], evaluate: [urban, campus, unseen, riverside]}
