# Camargo et al. 2021 (J Biomech 119:110320, CC BY 4.0) as distributed on Mendeley Data:
#   <root>/<subject>/<date>/<levelground|ramp|stair|treadmill>/<sensor>/<trial>.mat (+ SubjectInfo.mat)
# Point root at your unzipped copy, e.g. dataset.root=/data/camargo2021
# Signals, signs and labels: see gaitexp.datasets.camargo2021; bad input: docs/bad_input.md
defaults:
  - base_camargo2021
  - _self_
root: ../data/camargo2021
subjects: null            # e.g. [AB06, AB07, AB08] (the paper used three subjects)
modes: null               # paper labels scored; null = all
ambulation: [levelground, ramp, stair, treadmill]
trials: ["*"]             # globs on the trial name, case-insensitive, e.g. ["ramp_*", "stair_1_*"]
exclude: []               # e.g. ["AB08/stair_1_r_*"]
sides: [R, L]
knee_sign: auto           # OpenSim knee_angle is negative in flexion -> multiplied by -1
pelvis_tilt_sign: 1       # thigh = pelvis_tilt + hip_flexion (OpenSim: tilt + posterior)
label_resample: previous  # conditions labels onto the ik time base: previous | nearest
label_map: {}             # extra labels, e.g. {turn1: LW}
imu_segment: foot         # foot | shank -> foot_acc_up_mps2
imu_side: R
imu_up_axis: auto
