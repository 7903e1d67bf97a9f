name: 4step
description: >
  KDF / InCloud / CCL 4-step protocol on the real datasets: Oxford -> DCC -> Riverside ->
  In-house. Thresholds from the paper (Sec. V-A). Prepare the data first (docs/datasets.md).
prepared: data/real-prepared
environments:
  oxford: {style: multi_session, train_positive_m: 10, train_negative_m: 50, test_m: 25,
           prepare: "clpr prepare oxford BENCHMARK_DATASETS --out data/real-prepared --add"}
  dcc: {style: single_session, train_positive_m: 10, train_negative_m: 20, test_m: 10, time_window_s: 90,
        prepare: "clpr prepare mulran MULRAN_ROOT --env DCC Riverside --out data/real-prepared --add"}
  riverside: {style: single_session, train_positive_m: 10, train_negative_m: 20, test_m: 10, time_window_s: 90,
              prepare: "clpr prepare mulran MULRAN_ROOT --env DCC Riverside --out data/real-prepared --add"}
  inhouse: {style: multi_session, train_positive_m: 10, train_negative_m: 50, test_m: 25,
            eval_sets: [business, residential, university],
            prepare: "clpr prepare inhouse BENCHMARK_DATASETS --out data/real-prepared --add"}
steps:
  - {train: [oxford], evaluate: [oxford]}
  - {train: [dcc], evaluate: [oxford, dcc]}
  - {train: [riverside], evaluate: [oxford, dcc, riverside]}
  - {train: [inhouse], evaluate: [oxford, dcc, riverside, inhouse]}
