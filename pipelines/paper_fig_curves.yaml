description: |
  Fig. 5 - gait phase and knee/ankle curves, mean ± SD over the cycle per method, for one
  subject (the last one, like the paper's subject 8).
overrides:
  - smoother=kalman
  - evaluation=in_sample
  - dataset.modes=[LW_slow,LW_fast,LW,RA,RD,SA,SD]
sweep:
  estimator: [piecewise_sigmoid, atan2_int, atan2_dot]
deps:
  - ${dataset.root}/${dataset.pattern}
keep: [traces]
outs:
  - {kind: curves, name: fig_curves, subject: auto, modes: [LW_slow, LW_fast, LW, RA, RD, SA, SD]}
