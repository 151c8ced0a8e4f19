description: |
  Closed loop on the simulated prosthesis (plant=prosthesis, controller=virtual_constraint_pd):
  the batch phase (recorded heel strikes) vs the streaming path (+experiment=realtime:
  PhaseTracker at the sensor rate, online foot-IMU heel-strike trigger), each at the paper's
  0.03 s control period and at 1 ms; phase error, knee/ankle tracking of the virtual
  constraint, joint currents, per mode.
  Synthetic: gaitexp-pipeline run closed_loop_prosthesis --publish docs/results/tables/synthetic
  Real (Xsens, knee only): gaitexp-pipeline run closed_loop_prosthesis dataset=tidy dataset.root=../shared/data/real "dataset.pattern='xsens/*'" --publish docs/results/tables
  Results and reading: docs/results/closed_loop_prosthesis_streaming.md.
sweep:
  controller.control_period_s: [0.03, 0.001]
jobs:
  - {label: batch_phase, overrides: [controller=virtual_constraint_pd, plant=prosthesis]}
  - {label: streaming, overrides: [+experiment=realtime]}
deps:
  - ${dataset.root}/${dataset.pattern}
keep: [traces]
outs:
  - kind: columns
    name: tracking_lw
    title: "Closed loop, level walking (LW): phase, virtual-constraint tracking and current per run (angles in °, currents in A)"
    mode: LW
    caption: ""
    row_title: &row "phase source, control period"
    labels: &runs
      "batch_phase,0.03": "batch phase, recorded heel strikes, 0.03 s"
      "batch_phase,0.001": "batch phase, recorded heel strikes, 1 ms"
      "streaming,0.03": "streaming (`+experiment=realtime`, foot-IMU trigger), 0.03 s"
      "streaming,0.001": "streaming (`+experiment=realtime`, foot-IMU trigger), 1 ms"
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
  - {kind: realtime, name: streaming_vs_paper, job: "streaming,0.03", n_cycles: 6, modes: [LW_slow, LW]}
