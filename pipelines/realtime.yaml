description: |
  Closed loop (paper Fig. 7) - streaming phase estimate driving the simulated prosthesis
  (plant=prosthesis, controller=virtual_constraint_pd) on LW; uses +experiment=realtime.
overrides:
  - +experiment=realtime
jobs:
  - label: realtime
deps:
  - ${dataset.root}/${dataset.pattern}
keep: [traces]
outs:
  - {kind: realtime, name: realtime, n_cycles: 6, modes: [LW_slow, LW]}
