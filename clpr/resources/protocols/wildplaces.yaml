name: wildplaces
description: >
  Wild-Places' two forests as a 2-step continual protocol: Venman, then Karawatha (Wild-Places'
  thresholds: positives 3 m, negatives 20 m, a correct retrieval within 3 m). `clpr eval` of a
  finished run adds Wild-Places' own inter- and intra-sequence metrics (docs/datasets.md).
prepared: data/wildplaces-prepared
environments:
  venman: {style: multi_session, train_positive_m: 3, train_negative_m: 20, test_m: 3,
           prepare: "clpr prepare wildplaces WILDPLACES_ROOT --out data/wildplaces-prepared"}
  karawatha: {style: multi_session, train_positive_m: 3, train_negative_m: 20, test_m: 3,
              prepare: "clpr prepare wildplaces WILDPLACES_ROOT --out data/wildplaces-prepared"}
steps:
  - {train: [venman], evaluate: [venman]}
  - {train: [karawatha], evaluate: [venman, karawatha]}
