description: |
  Table II - the paper's method (piecewise_sigmoid + kalman, in-sample) on the 5 steady and
  8 transition modes: ŝ, s̃, knee and ankle ME / RMSE / r beside the published numbers.
overrides:
  - estimator=piecewise_sigmoid
  - smoother=kalman
  - evaluation=in_sample
  - dataset.modes=[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]
jobs:
  - label: piecewise_sigmoid   # shared with paper_fig_model, ablation_retraction, beyond_paper
deps:
  - ${dataset.root}/${dataset.pattern}
outs:
  - {kind: table2, name: table2}
