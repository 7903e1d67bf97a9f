name: cross-sensor
description: >
  One route, sensor after sensor (HeLiPR): Ouster -> Velodyne -> Aeva -> Avia (Livox), each
  step trained on one LiDAR's scans of the training location and evaluated on every sensor met
  so far at the test location (positives 10 m, negatives 20 m, correct within 10 m). `clpr eval`
  of a finished run adds HeLiPR's cross-sensor Recall@1/@5 on its overlap ground truth.
prepared: data/helipr-prepared
environments:
  helipr_ouster: {style: multi_session, train_positive_m: 10, train_negative_m: 20, test_m: 10,
                  prepare: "clpr prepare helipr HELIPR_ROOT --out data/helipr-prepared"}
  helipr_velodyne: {style: multi_session, train_positive_m: 10, train_negative_m: 20, test_m: 10,
                    prepare: "clpr prepare helipr HELIPR_ROOT --out data/helipr-prepared"}
  helipr_aeva: {style: multi_session, train_positive_m: 10, train_negative_m: 20, test_m: 10,
                prepare: "clpr prepare helipr HELIPR_ROOT --out data/helipr-prepared"}
  helipr_avia: {style: multi_session, train_positive_m: 10, train_negative_m: 20, test_m: 10,
                prepare: "clpr prepare helipr HELIPR_ROOT --out data/helipr-prepared"}
steps:
  - {train: [helipr_ouster], evaluate: [helipr_ouster]}
  - {train: [helipr_velodyne], evaluate: [helipr_ouster, helipr_velodyne]}
  - {train: [helipr_aeva], evaluate: [helipr_ouster, helipr_velodyne, helipr_aeva]}
  - {train: [helipr_avia], evaluate: [helipr_ouster, helipr_velodyne, helipr_aeva, helipr_avia]}
