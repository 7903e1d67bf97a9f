# Beyond KDF on the embedded benchmark, demo schedule, seeds 0-2, against KDF on the
# same runs (`reuse_sweeps`: KDF is Table II's cells; every cell
# starts from Table II's step 1 of its seed, so seeds pair). Memory policies (loss-aware: KDF+'s
# sampling; coverage: LifelongPR's selection), KDF+'s rehearsal enhancement, both together (the
# KDF+ configuration), and fusion at a constant descriptor size (kdf-compact).
name: beyond-kdf-synth
protocol: synth-4step
config: ../configs/demo.yaml
methods:
  - {name: kdf, overrides: [memory.policy=loss_aware], label: KDF + loss-aware memory}
  - {name: kdf, overrides: [memory.policy=coverage], label: KDF + coverage memory}
  # one spatial region per pair: does spatial coverage explain the loss-aware memory's forgetting?
  - name: kdf
    overrides: [memory.policy=loss_aware, memory.policy_params.pairs_per_region=1]
    label: KDF + loss-aware memory (region per pair)
  - {name: kdf-plus, label: KDF + rehearsal}
  - {name: kdf-plus, overrides: [memory.policy=loss_aware], label: KDF+ (loss-aware + rehearsal)}
  - {name: kdf-compact, label: KDF compact fusion}
  - {name: kdf, label: KDF}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0, 1, 2]
reuse_sweeps: [table2-seeds-synth]  # folders beside this one's: shared cells, step 1s
reference: KDF
tables: [methods]
