# How far `make demo`'s two numbers move when only the CPU kernels change: seed 0 of the
# Fine-tuning and KDF rows of the demo-schedule Table II (the cells `make demo` runs), trained
# again with torch's default (non-AVX) ATen kernels instead of the AVX2 / AVX-512 ones, whose
# reductions add in another order. Its records have the
# definitions of table2-seeds-synth's, so the results page sets them side by side ("the same
# cell on other machines") with the rows' seed spread. Run it as
#   ATEN_CPU_CAPABILITY=default clpr sweep sweeps/demo-kernels-synth.yaml --background --jobs 2
# (each record names the kernels torch used, so a run without the variable shows as such).
name: demo-kernels-synth
protocol: synth-4step
config: ../configs/demo.yaml
methods:
  - {name: finetune, label: Fine-tuning}
  - {name: kdf, label: KDF}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0]
reference: KDF
tables: [methods]
description: >
  The demo's cells (seed 0 of Fine-tuning and KDF, demo schedule) with torch's default (non-AVX) ATen
  kernels (`ATEN_CPU_CAPABILITY=default`), to set beside the same cells with the machine's
  vector kernels. Command: `ATEN_CPU_CAPABILITY=default clpr sweep
  sweeps/demo-kernels-synth.yaml --background --jobs 2`.
