# The joint-training bound of Table II with seeds: every environment of synth-4step learnt at
# once (protocol synth-joint), the demo schedule's step-1 length (10 epochs), MinkLoc3D.
name: joint-seeds-synth
protocol: synth-joint
config: ../configs/demo.yaml
methods:
  - {name: joint, label: Joint}
backbones:
  - {name: minkloc3d, params: {voxel_size: 0.02}}
seeds: [0, 1, 2]
tables: [methods]
