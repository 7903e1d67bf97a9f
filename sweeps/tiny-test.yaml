# A sweep small enough for the test suite: two methods, one backbone, the tiny benchmark.
name: tiny-test
protocol: synth-2step
overrides: [optim.epochs=1, batch.initial=8, memory.pairs=8, eval.batch=64]
methods:
  - {name: finetune}
  - {name: kdf}
backbones:
  - {name: minkloc3d}
seeds: [0]
tables: [methods, generalization]
