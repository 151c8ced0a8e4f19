description: |
  The paper's claims one by one - piecewise beats phi & int phi and phi & dphi (and the
  -37.6 % figure), the Kalman smoother improves s_hat, the retraction stage matters in late
  swing, RD/SD are the hardest modes, the real-time error - each with gaitexp's number
  in-sample and leave-one-subject-out and a verdict by the rule stated in the table
  (src/gaitexp/pipelines/claims.py). Results and reading: docs/results/paper_claims.md.
jobs:
  # Table III jobs (the same configs as pipelines/paper_table3.yaml, + LOSO twins)
  - {label: piecewise_in_sample, overrides: [estimator=piecewise_sigmoid, smoother=kalman, evaluation=in_sample, "dataset.modes=[LW_slow,LW_fast,LW,RA,RD,SA,SD]"]}
  - {label: atan2_int_in_sample, overrides: [estimator=atan2_int, smoother=kalman, evaluation=in_sample, "dataset.modes=[LW_slow,LW_fast,LW,RA,RD,SA,SD]"]}
  - {label: atan2_dot_in_sample, overrides: [estimator=atan2_dot, smoother=kalman, evaluation=in_sample, "dataset.modes=[LW_slow,LW_fast,LW,RA,RD,SA,SD]"]}
  - {label: piecewise_loso, overrides: [estimator=piecewise_sigmoid, smoother=kalman, evaluation=loso, "dataset.modes=[LW_slow,LW_fast,LW,RA,RD,SA,SD]"]}
  - {label: atan2_int_loso, overrides: [estimator=atan2_int, smoother=kalman, evaluation=loso, "dataset.modes=[LW_slow,LW_fast,LW,RA,RD,SA,SD]"]}
  - {label: atan2_dot_loso, overrides: [estimator=atan2_dot, smoother=kalman, evaluation=loso, "dataset.modes=[LW_slow,LW_fast,LW,RA,RD,SA,SD]"]}
  # Table II job = ablation_retraction's with_retraction (13 modes), its no-retraction twin, + LOSO
  - {label: table2_in_sample, overrides: [estimator=piecewise_sigmoid, smoother=kalman, evaluation=in_sample, estimator.retraction=true, "dataset.modes=[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]"]}
  - {label: without_retraction_in_sample, overrides: [estimator=piecewise_sigmoid, smoother=kalman, evaluation=in_sample, estimator.retraction=false, "dataset.modes=[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]"]}
  - {label: table2_loso, overrides: [estimator=piecewise_sigmoid, smoother=kalman, evaluation=loso, estimator.retraction=true, "dataset.modes=[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]"]}
  - {label: without_retraction_loso, overrides: [estimator=piecewise_sigmoid, smoother=kalman, evaluation=loso, estimator.retraction=false, "dataset.modes=[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]"]}
  # closed loop, +experiment=realtime (in-sample, as the paper's experiment: subject 8's own models)
  - {label: realtime_in_sample, overrides: [+experiment=realtime]}
deps:
  - ${dataset.root}/${dataset.pattern}
outs:
  - kind: claims
    name: paper_claims
    late_swing_from_pct: 85
    evaluations:
      in_sample:
        piecewise: piecewise_in_sample
        atan2_int: atan2_int_in_sample
        atan2_dot: atan2_dot_in_sample
        table2: table2_in_sample
        without_retraction: without_retraction_in_sample
        realtime: realtime_in_sample
      loso:
        piecewise: piecewise_loso
        atan2_int: atan2_int_loso
        atan2_dot: atan2_dot_loso
        table2: table2_loso
        without_retraction: without_retraction_loso
        not_run:
          realtime: >-
            no LOSO closed-loop job: the paper's prosthesis run used subject 8's own models
            (in-sample), and in ../shared/data/real only one subject has the foot-IMU
            recordings the heel-strike trigger of +experiment=realtime needs (LOSO needs >= 2)
