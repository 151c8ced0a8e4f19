# segmentation=thigh under trigger_preset=realtime (+experiment=realtime): the streaming twin
# ignores stance bumps (a confirmed maximum whose swing is below 20 deg and that comes before 0.4
# of the running stride time after the last heel strike) and caps the swing-dependent delay at
# 0.3 s. Chosen subject-wise on the HipExo recordings (benchmarks/realtime_setting_choice.py:
# each held-out subject's values picked on the other five): swing 20 deg and phase 0.4 in all
# six folds, the cap 0.3 s in three (0.27 / 0.33 in the others); docs/results/realtime_tracking.md.
stance_bump_swing_deg: 20
stance_bump_phase: 0.4
delay_max_s: 0.3
