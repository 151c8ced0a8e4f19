description: |
  Real-time tracking on the real recordings (the paper tested level walking only): the device
  path (+experiment=realtime: PhaseTracker sample by sample, heel strikes from the configured
  segmentation's online twin, controller every 0.03 s on the simulated prosthesis) against the
  same configuration in batch (plant.phase_source=batch) and with the recorded heel strikes
  replayed (segmentation=events smoother.wrap=false: the oracle, no latency to bridge), thigh only on all 13 modes of HipExo (segmentation=thigh, in-sample and leave-one-subject-out,
  also label-free estimator=piecewise_online) and with the foot IMU on the Xsens walks
  (segmentation=foot_acc, in-sample: one subject); and the trigger-free thigh-only device
  (+experiment=realtime_hmm: estimator=phase_hmm, a forward filter of the phase, heel strikes where
  its phase wraps); s̃ RMSE
  linear and circular, the trigger report, the paper's Fig. 7 analogue per mode.
  Run: gaitexp-pipeline run realtime dataset=tidy dataset.root=../shared/data/real --publish docs/results/tables
  Results and reading: docs/results/realtime_tracking.md.
datasets: [tidy]  # the jobs pick the HipExo and Xsens folders of the real tree (dataset.pattern)
overrides:
  - dataset.modes=[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]
jobs:
  # thigh only: HipExo (no foot sensor, no knee/ankle angles)
  - {label: hipexo_recorded_in_sample, overrides: ["dataset.pattern='hipexo/*'", evaluation=in_sample, +experiment=realtime, segmentation=events, smoother.wrap=false]}
  - {label: hipexo_batch_in_sample, overrides: ["dataset.pattern='hipexo/*'", evaluation=in_sample, +experiment=realtime, segmentation=thigh, plant.phase_source=batch]}
  - {label: hipexo_streaming_in_sample, overrides: ["dataset.pattern='hipexo/*'", evaluation=in_sample, +experiment=realtime, segmentation=thigh]}
  - {label: hipexo_streaming_label_free_in_sample, overrides: ["dataset.pattern='hipexo/*'", evaluation=in_sample, +experiment=realtime, segmentation=thigh, estimator=piecewise_online, model_by=global]}
  - {label: hipexo_recorded_loso, overrides: ["dataset.pattern='hipexo/*'", evaluation=loso, +experiment=realtime, segmentation=events, smoother.wrap=false]}
  - {label: hipexo_batch_loso, overrides: ["dataset.pattern='hipexo/*'", evaluation=loso, +experiment=realtime, segmentation=thigh, plant.phase_source=batch]}
  - {label: hipexo_streaming_loso, overrides: ["dataset.pattern='hipexo/*'", evaluation=loso, +experiment=realtime, segmentation=thigh]}
  - {label: hipexo_streaming_label_free_loso, overrides: ["dataset.pattern='hipexo/*'", evaluation=loso, +experiment=realtime, segmentation=thigh, estimator=piecewise_online, model_by=global]}
  # the restart anchor at the thigh maximum's first sample (no PeakShape): what the peak time adds
  - {label: hipexo_streaming_loso_max_sample, overrides: ["dataset.pattern='hipexo/*'", evaluation=loso, +experiment=realtime, segmentation=thigh, segmentation.peak_offset_s=0, segmentation.peak_fall_gain=0, segmentation.peak_rise_gain=0, segmentation.peak_rise5_gain=0]}
  # the device's thigh trigger without its realtime settings (trigger_preset=offline: stance bumps not ignored, delay not capped)
  - {label: hipexo_streaming_loso_offline_trigger, overrides: ["dataset.pattern='hipexo/*'", evaluation=loso, +experiment=realtime, segmentation=thigh, trigger_preset=offline]}
  # no trigger at all: estimator=phase_hmm filters the phase from the thigh (+experiment=realtime_hmm)
  - {label: hipexo_hmm_in_sample, overrides: ["dataset.pattern='hipexo/*'", evaluation=in_sample, +experiment=realtime_hmm]}
  - {label: hipexo_hmm_batch_loso, overrides: ["dataset.pattern='hipexo/*'", evaluation=loso, +experiment=realtime_hmm, plant.phase_source=batch]}
  - {label: hipexo_hmm_loso, overrides: ["dataset.pattern='hipexo/*'", evaluation=loso, +experiment=realtime_hmm]}
  - {label: hipexo_hmm_label_free_loso, overrides: ["dataset.pattern='hipexo/*'", evaluation=loso, +experiment=realtime_hmm, model_by=global]}
  # foot IMU: the Xsens walks (one subject, level walking, knee angle recorded)
  - {label: xsens_recorded, overrides: ["dataset.pattern='xsens/*'", evaluation=in_sample, +experiment=realtime, segmentation=events, smoother.wrap=false]}
  - {label: xsens_batch, overrides: ["dataset.pattern='xsens/*'", evaluation=in_sample, +experiment=realtime, segmentation=foot_acc, plant.phase_source=batch]}
  - {label: xsens_streaming, overrides: ["dataset.pattern='xsens/*'", evaluation=in_sample, +experiment=realtime, segmentation=foot_acc]}
  - {label: xsens_hmm, overrides: ["dataset.pattern='xsens/*'", evaluation=in_sample, +experiment=realtime_hmm]}
deps:
  - ${dataset.root}/${dataset.pattern}
keep: [traces]
outs:
  - kind: columns
    name: thigh_only_pooled
    title: "Thigh only (HipExo, 6 subjects, 13 modes): phase error and trigger, pooled over every scored stride"
    caption: ""
    row_title: "heel strikes, phase path, evaluation"
    jobs: [hipexo_recorded_in_sample, hipexo_batch_in_sample, hipexo_streaming_in_sample, hipexo_streaming_label_free_in_sample,
           hipexo_recorded_loso, hipexo_batch_loso, hipexo_streaming_loso, hipexo_streaming_label_free_loso,
           hipexo_streaming_loso_max_sample, hipexo_streaming_loso_offline_trigger,
           hipexo_hmm_in_sample, hipexo_hmm_batch_loso, hipexo_hmm_loso, hipexo_hmm_label_free_loso]
    labels: &labels
      hipexo_recorded_in_sample: "recorded (`segmentation=events`), in-sample"
      hipexo_batch_in_sample: "`segmentation=thigh`, batch, in-sample"
      hipexo_streaming_in_sample: "`segmentation=thigh`, streaming, in-sample"
      hipexo_streaming_label_free_in_sample: "`segmentation=thigh`, streaming, `piecewise_online` (no label), in-sample"
      hipexo_recorded_loso: "recorded (`segmentation=events`), LOSO"
      hipexo_batch_loso: "`segmentation=thigh`, batch, LOSO"
      hipexo_streaming_loso: "`segmentation=thigh`, streaming, LOSO"
      hipexo_streaming_label_free_loso: "`segmentation=thigh`, streaming, `piecewise_online` (no label), LOSO"
      hipexo_streaming_loso_max_sample: "`segmentation=thigh`, streaming, LOSO, restart from the maximum's first sample (`peak_*=0`)"
      hipexo_streaming_loso_offline_trigger: "`segmentation=thigh`, streaming, LOSO, offline trigger settings (`trigger_preset=offline`: stance bumps not ignored, delay not capped)"
      hipexo_hmm_in_sample: "where the phase wraps (`phase_hmm`, thigh only, no trigger), streaming, in-sample"
      hipexo_hmm_batch_loso: "`phase_hmm` (no heel strikes read), batch, LOSO"
      hipexo_hmm_loso: "where the phase wraps (`phase_hmm`), streaming, LOSO"
      hipexo_hmm_label_free_loso: "where the phase wraps (`phase_hmm`), streaming, no label (`model_by=global`), LOSO"
      xsens_recorded: "recorded (`segmentation=events`)"
      xsens_hmm: "where the phase wraps (`phase_hmm`, thigh only, no trigger), streaming"
      xsens_batch: "`segmentation=foot_acc`, batch"
      xsens_streaming: "`segmentation=foot_acc`, streaming"
    columns:
      - {signal: s_tilde, metric: RMSE, head: "s̃ RMSE % (linear)"}
      - {signal: s_tilde, metric: RMSE_circ, head: "s̃ RMSE % (circular)"}
      - {signal: s_hat, metric: RMSE_circ, head: "ŝ RMSE % (circular)"}
      - {signal: heel_strike, metric: matched_pct, head: "heel strikes matched %", digits: 1}
      - {signal: heel_strike, metric: false_pct, head: "false %", digits: 1}
      - {signal: heel_strike, metric: latency_median_ms, head: "latency median ms", digits: 0}
      - {signal: heel_strike, metric: latency_p90_ms, head: "latency p90 ms", digits: 0}
  - kind: columns
    name: thigh_only_s_tilde_per_mode
    title: "Thigh only (HipExo) per mode: s̃ RMSE, linear"
    caption: "% of the cycle"
    row_title: "heel strikes, phase path, evaluation"
    jobs: &hipexo [hipexo_recorded_in_sample, hipexo_batch_in_sample, hipexo_streaming_in_sample, hipexo_streaming_label_free_in_sample,
                   hipexo_hmm_in_sample, hipexo_recorded_loso, hipexo_batch_loso, hipexo_streaming_loso,
                   hipexo_streaming_label_free_loso, hipexo_hmm_loso, hipexo_hmm_label_free_loso]
    labels: *labels
    columns: &modes [LW, RA, RD, SA, SD, LW-RA, RA-LW, LW-RD, RD-LW, LW-SA, SA-LW, LW-SD, SD-LW, all]
  - kind: columns
    name: thigh_only_s_tilde_circ_per_mode
    title: "Thigh only (HipExo) per mode: s̃ RMSE, circular (error wrapped into ±50 %)"
    caption: "% of the cycle"
    metric: RMSE_circ
    row_title: "heel strikes, phase path, evaluation"
    jobs: *hipexo
    labels: *labels
    columns: *modes
  - kind: heel_strikes
    name: thigh_only_heel_strikes
    title: "Thigh only (HipExo, LOSO): heel strikes per mode from the thigh trigger (batch, streaming, no label) and where `phase_hmm`'s phase wraps (per mode, no label)"
    jobs: [hipexo_batch_loso, hipexo_streaming_loso, hipexo_streaming_label_free_loso, hipexo_hmm_loso, hipexo_hmm_label_free_loso]
    short: {hipexo_batch_loso: batch, hipexo_streaming_loso: streaming, hipexo_streaming_label_free_loso: "no label",
            hipexo_hmm_loso: "phase_hmm", hipexo_hmm_label_free_loso: "phase_hmm no label"}
  - kind: columns
    name: foot_imu
    title: "Foot IMU (Xsens walks, 1 subject, level walking, in-sample): phase, trigger and knee tracking"
    caption: "angles in °"
    row_title: "heel strikes, phase path"
    jobs: &xsens [xsens_recorded, xsens_batch, xsens_streaming, xsens_hmm]
    labels: *labels
    columns:
      - {signal: s_tilde, metric: RMSE, head: "s̃ RMSE % (linear)"}
      - {signal: s_tilde, metric: RMSE_circ, head: "s̃ RMSE % (circular)"}
      - {signal: heel_strike, metric: matched_pct, head: "heel strikes matched %", digits: 1}
      - {signal: heel_strike, metric: false_pct, head: "false %", digits: 1}
      - {signal: heel_strike, metric: latency_median_ms, head: "latency median ms", digits: 0}
      - {signal: heel_strike, metric: latency_p90_ms, head: "latency p90 ms", digits: 0}
      - {signal: knee, metric: RMSE, head: "knee des−ref RMSE"}
      - {signal: knee_sim_vs_desired, metric: RMSE, head: "knee sim−des RMSE"}
  - kind: heel_strikes
    name: foot_imu_heel_strikes
    title: "Foot IMU (Xsens): heel strikes from the foot acceleration, and where the thigh-only `phase_hmm` phase wraps"
    jobs: [xsens_batch, xsens_streaming, xsens_hmm]
    short: {xsens_batch: batch, xsens_streaming: streaming, xsens_hmm: "phase_hmm"}
    modes: [LW]
  - {kind: realtime, name: foot_imu_vs_paper, job: xsens_streaming, n_cycles: 6, modes: [LW_slow, LW]}
  - {kind: realtime_modes, name: fig7_thigh_only, job: hipexo_streaming_in_sample, n_cycles: 4, title: "thigh only, streaming, in-sample"}
  - {kind: realtime_modes, name: fig7_foot_imu, job: xsens_streaming, n_cycles: 4, modes: [LW], title: "foot IMU, streaming, in-sample"}
