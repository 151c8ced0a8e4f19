description: |
  Table III - three estimators (piecewise_sigmoid, atan2_int = phi & int phi, atan2_dot =
  phi & dphi) on LW_slow, LW_fast, RA, RD, SA, SD (+ LW when the data has no speed split).
overrides:
  - smoother=kalman
  - evaluation=in_sample
  - dataset.modes=[LW_slow,LW_fast,LW,RA,RD,SA,SD]
sweep:
  estimator: [piecewise_sigmoid, atan2_int, atan2_dot]
deps:
  - ${dataset.root}/${dataset.pattern}
outs:
  - {kind: table3, name: table3, figure: true}   # + figures/table3.png|.pdf: s̃ RMSE bars, the paper beside
