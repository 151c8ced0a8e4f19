# A folder of tidy trial files (Parquet/CSV), one leg per file, e.g. dataset.root=../shared/data/real
# Lab exports: map column names and units here, e.g.
#   columns: {thigh: ThighAngle, time: Time, heel_strike: HS, mode: Activity}
#   thigh_unit: rad        # deg | rad | auto (auto: range < 3.5 -> radians, counted repair)
# Other parameters and their defaults: TidyDataset's signature (`gaitexp dataset=tidy --cfg job`).
# Bad input (NaN runs, spikes, duplicate stamps, ...): see docs/bad_input.md
defaults:
  - /schema/dataset/tidy@_here_
  - _self_
root: ../shared/data/real
