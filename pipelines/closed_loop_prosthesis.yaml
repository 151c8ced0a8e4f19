description: |
  Closed loop on the simulated prosthesis (plant=prosthesis, controller=virtual_constraint_pd)
  with the batch phase (recorded heel strikes) at the paper's 0.03 s control period and at
  1 ms: knee/ankle tracking of the virtual constraint, joint currents, per mode. The streaming
  device path (+experiment=realtime) is the realtime pipeline's (docs/results/realtime_tracking.md).
  Synthetic: gaitexp-pipeline run closed_loop_prosthesis --publish docs/results/tables/synthetic
  Real (Xsens, knee only): gaitexp-pipeline run closed_loop_prosthesis dataset=tidy dataset.root=../shared/data/real "dataset.pattern='xsens/*'" --publish docs/results/tables
  Results and reading: docs/results/closed_loop_prosthesis_streaming.md.
sweep:
  controller.control_period_s: [0.03, 0.001]
jobs:
  - {label: batch_phase, overrides: [controller=virtual_constraint_pd, plant=prosthesis]}
deps:
  - ${dataset.root}/${dataset.pattern}
keep: [traces]
outs:
  - kind: columns
    name: tracking_lw
    title: "Closed loop, level walking (LW): phase, virtual-constraint tracking and current per run (angles in °, currents in A)"
    mode: LW
    caption: ""
    row_title: &row "control period"
    labels: &runs
      "batch_phase,0.03": "0.03 s (the paper's)"
      "batch_phase,0.001": "1 ms"
    columns:
      - {signal: s_tilde, head: "s̃ RMSE %"}
      - {signal: knee_sim_vs_desired, head: knee sim−des RMSE}
      - {signal: knee_sim_vs_desired, metric: ME, head: knee sim−des ME}
      - {signal: knee_sim_vs_desired, metric: r, head: knee sim−des r, digits: 3}
      - {signal: knee_sim_vs_ref, head: knee sim−ref RMSE}
      - {signal: knee, head: knee des−ref RMSE (open loop)}
      - {signal: ankle_sim_vs_desired, head: ankle sim−des RMSE}
      - {signal: ankle_sim_vs_ref, head: ankle sim−ref RMSE}
      - {signal: knee_current_a, metric: RMS, head: knee current RMS}
      - {signal: knee_current_a, metric: peak, head: knee current peak}
      - {signal: ankle_current_a, metric: peak, head: ankle current peak}
  - kind: columns
    name: knee_tracking_per_mode
    title: "Knee tracking of the virtual constraint per mode"
    signal: knee_sim_vs_desired
    caption: "knee sim−des RMSE, °"
    row_title: *row
    labels: *runs
    columns: [LW, RA, RD, SA, SD, all]
  - kind: columns
    name: ankle_tracking_per_mode
    title: "Ankle tracking of the virtual constraint per mode"
    signal: ankle_sim_vs_desired
    caption: "ankle sim−des RMSE, °"
    row_title: *row
    labels: *runs
    columns: [LW, RA, RD, SA, SD, all]
