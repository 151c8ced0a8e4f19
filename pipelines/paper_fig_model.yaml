description: |
  Fig. 1 - the piecewise monotonic model: thigh angle with the stance / swing / retraction
  stages shaded and the fitted model, ŝ and s̃ against the true phase.
overrides:
  - estimator=piecewise_sigmoid
  - smoother=kalman
  - evaluation=in_sample
  - dataset.modes=[LW,RA,RD,SA,SD]
jobs:
  - label: piecewise_sigmoid
deps:
  - ${dataset.root}/${dataset.pattern}
keep: [traces, models]
outs:
  - {kind: model, name: fig_model, modes: steady, n_cycles: 3}
