description: |
  Fig. 1 - the piecewise monotonic model: thigh angle with the stance / swing / retraction
  stages shaded and the fitted model, ŝ and s̃ against the true phase.
overrides:
  - estimator=piecewise_sigmoid
  - smoother=kalman
  - evaluation=in_sample
  - dataset.modes=[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]   # = the Table II job (shared in the cache)
jobs:
  - label: piecewise_sigmoid
deps:
  - ${dataset.root}/${dataset.pattern}
keep: [traces, models]
outs:
  - {kind: model, name: fig_model, modes: steady, n_cycles: 3}
