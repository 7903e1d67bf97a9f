name: synth-4step
description: >
  The paper's 4-step protocol on the embedded benchmark: urban (Oxford) -> campus (DCC) ->
  riverside (Riverside) -> suburb (In-house); unseen (KITTI-like) evaluated after the last step.
prepared: data/synth-small-prepared
environments:
  urban: {style: multi_session, train_positive_m: 10, train_negative_m: 50, test_m: 25}
  campus: {style: single_session, train_positive_m: 10, train_negative_m: 20, test_m: 10, time_window_s: 90}
  riverside: {style: single_session, train_positive_m: 10, train_negative_m: 20, test_m: 10, time_window_s: 90}
  suburb: {style: multi_session, train_positive_m: 10, train_negative_m: 50, test_m: 25}
  unseen: {style: single_session, test_m: 3, time_window_s: 30}
steps:
  - {train: [urban], evaluate: [urban]}
  - {train: [campus], evaluate: [urban, campus]}
  - {train: [riverside], evaluate: [urban, campus, riverside]}
  - {train: [suburb], evaluate: [urban, campus, riverside, suburb, unseen]}
