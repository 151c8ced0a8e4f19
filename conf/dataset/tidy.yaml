# A folder of tidy trial files (Parquet/CSV), e.g. dataset.root=../shared/data/real
defaults:
  - base_tidy
  - _self_
root: ../shared/data/real
