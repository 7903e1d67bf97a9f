name: kitti-generalization
description: >
  The paper's second protocol (Table III): the 4-step protocol Oxford -> DCC -> Riverside ->
  In-house, then Recall@1 on KITTI sequences 00, 02, 07 and 08, never trained on (3 m revisits,
  30 s exclusion). Prepare the data first (docs/datasets.md).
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
  kitti_00: {style: single_session, test_m: 3, time_window_s: 30,
             prepare: "clpr prepare kitti KITTI_ODOMETRY/dataset --seq 00 02 07 08 --out data/real-prepared --add"}
  kitti_02: {style: single_session, test_m: 3, time_window_s: 30,
             prepare: "clpr prepare kitti KITTI_ODOMETRY/dataset --seq 00 02 07 08 --out data/real-prepared --add"}
  kitti_07: {style: single_session, test_m: 3, time_window_s: 30,
             prepare: "clpr prepare kitti KITTI_ODOMETRY/dataset --seq 00 02 07 08 --out data/real-prepared --add"}
  kitti_08: {style: single_session, test_m: 3, time_window_s: 30,
             prepare: "clpr prepare kitti KITTI_ODOMETRY/dataset --seq 00 02 07 08 --out data/real-prepared --add"}
steps:
  - {train: [oxford], evaluate: [oxford]}
  - {train: [dcc], evaluate: [oxford, dcc]}
  - {train: [riverside], evaluate: [oxford, dcc, riverside]}
  - {train: [inhouse], evaluate: [oxford, dcc, riverside, inhouse, kitti_00, kitti_02, kitti_07, kitti_08]}
