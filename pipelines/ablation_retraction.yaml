description: |
  Ablation - the piecewise model with vs without the retraction stage, per mode and per
  true-phase bin (the paper's claim: the retraction stage removes late-swing saturation).
overrides:
  - estimator=piecewise_sigmoid
  - smoother=kalman
  - evaluation=in_sample
  - dataset.modes=[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]
jobs:
  - {label: with_retraction, overrides: [estimator.retraction=true]}
  - {label: without_retraction, overrides: [estimator.retraction=false]}
deps:
  - ${dataset.root}/${dataset.pattern}
keep: [phase_bins]
outs:
  - {kind: ablation, name: ablation_retraction}
