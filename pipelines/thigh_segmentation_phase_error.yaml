description: |
  What thigh-only heel strikes cost the phase: +experiment=best (walker-calibrated piecewise_sigmoid + kalman_fused),
  leave-one-subject-out, with the recorded heel strikes (segmentation=events), with the thigh
  detector (segmentation=thigh: swing-dependent delay + retraction-end event) and with the
  thigh detector's fixed 0.14 s delay (no retraction-end event); circular s̃ RMSE, scored against
  the recorded heel strikes (the linear RMSE counts a misplaced reset as up to 100 %).
  Run on the real data: gaitexp-pipeline run thigh_segmentation_phase_error dataset=tidy dataset.root=../shared/data/real
  Results and reading: docs/results/thigh_segmentation.md.
overrides:
  - evaluation=loso
  - dataset.modes=[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]
  - +experiment=best
jobs:
  - {label: thigh, overrides: [segmentation=thigh]}
  - {label: thigh_fixed_delay, overrides: [segmentation=thigh, segmentation.delay_s=0.14, segmentation.delay_s_per_deg=0, segmentation.turn_deg=0]}
  - {label: recorded_heel_strikes, overrides: [segmentation=events]}
deps:
  - ${dataset.root}/${dataset.pattern}
outs:
  - {kind: compare, name: thigh_segmentation_s_tilde_circ, signal: s_tilde, metrics: [RMSE_circ], paper_ref: false, figure: false, title: "Heel strikes from the thigh vs recorded: circular s̃ RMSE per mode (+experiment=best, LOSO)"}
