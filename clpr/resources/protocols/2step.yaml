name: 2step
description: >
  InCloud's 2-step protocol on the real datasets: Oxford, then DCC + Riverside + In-house.
prepared: data/real-prepared
environments:
  oxford: {style: multi_session, train_positive_m: 10, train_negative_m: 50, test_m: 25}
  dcc: {style: single_session, train_positive_m: 10, train_negative_m: 20, test_m: 10, time_window_s: 90}
  riverside: {style: single_session, train_positive_m: 10, train_negative_m: 20, test_m: 10, time_window_s: 90}
  inhouse: {style: multi_session, train_positive_m: 10, train_negative_m: 50, test_m: 25,
            eval_sets: [business, residential, university]}
steps:
  - {train: [oxford], evaluate: [oxford]}
  - {train: [dcc, riverside, inhouse], evaluate: [oxford, dcc, riverside, inhouse]}
