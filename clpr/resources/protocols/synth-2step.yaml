name: synth-2step
description: >
  The paper's 2-step protocol on the embedded benchmark: urban, then campus + riverside + suburb
  together (InCloud's 2-step: DCC, Riverside and In-house form one stage).
prepared: data/synth-small-prepared
environments:
  urban: {style: multi_session, train_positive_m: 10, train_negative_m: 50, test_m: 25}
  campus: {style: single_session, train_positive_m: 10, train_negative_m: 20, test_m: 10, time_window_s: 90}
  riverside: {style: single_session, train_positive_m: 10, train_negative_m: 20, test_m: 10, time_window_s: 90}
  suburb: {style: multi_session, train_positive_m: 10, train_negative_m: 50, test_m: 25}
  unseen: {style: single_session, test_m: 3, time_window_s: 30}
steps:
  - {train: [urban], evaluate: [urban]}
  - {train: [campus, riverside, suburb], evaluate: [urban, campus, riverside, suburb, unseen]}
