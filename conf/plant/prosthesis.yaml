# Simulated powered knee + ankle on the recorded thigh (closed loop with the controller).
# Segment inertia from body mass/height (Winter 2009 Table 4.1, Dempster 1955); see gaitexp.plant.prosthesis.
# Needs controller=virtual_constraint_pd (it supplies the PD law and the control period).
defaults:
  - base_prosthesis
  - _self_
body_mass_kg: 75.0
height_m: 1.75
mass_scale: 1.0
internal_step_s: 0.0005
thigh_lowpass_hz: 10.0
coulomb_velocity_eps_rad_s: 0.02
velocity_from: encoder
knee:
  kt_nm_per_a: 0.04
  gear_ratio: 150.0
  efficiency: 0.8
  rotor_inertia_kgm2: 3.0e-6
  max_current_a: 20.0
  viscous_nms_per_rad: 0.5
  coulomb_nm: 1.0
  encoder_counts_per_rev: 16384
ankle:
  kt_nm_per_a: 0.04
  gear_ratio: 120.0
  efficiency: 0.8
  rotor_inertia_kgm2: 3.0e-6
  max_current_a: 20.0
  viscous_nms_per_rad: 0.3
  coulomb_nm: 0.5
  encoder_counts_per_rev: 16384
# batch: the controller reads the job's batch s_tilde at each tick (sample-and-hold);
# stream: the phase is recomputed on the device, a PhaseTracker updated once per tick
# (replaces s_hat/s_tilde/desired columns; batch ones kept as *_batch)
phase_source: batch
heel_strike_from: trigger   # stream only: trigger (online foot-IMU) | segmentation
trigger:
  threshold_mps2: 18.0
  refractory_s: 0.4
  gate_frac: 0.3
  min_jerk_mps3: 300.0
