# Camargo et al. 2021 (J Biomech 119:110320, CC BY 4.0) as distributed on Mendeley Data:
#   <root>/<subject>/<date>/<levelground|ramp|stair|treadmill>/<sensor>/<trial>.mat (+ SubjectInfo.mat)
# Point root at your unzipped copy, e.g. dataset.root=/data/camargo2021. Other parameters and their
# defaults: Camargo2021Dataset's signature (`gaitexp dataset=camargo2021 --cfg job` lists them), e.g.
#   dataset.subjects=[AB06,AB07,AB08]  (the paper used three)   dataset.trials='[ramp_*,stair_1_*]'
#   dataset.exclude='[AB08/stair_1_r_*]'   dataset.label_map='{turn1: LW}'
# Signals, signs and labels: see gaitexp.datasets.camargo2021; bad input: docs/bad_input.md
defaults:
  - /schema/dataset/camargo2021@_here_
  - _self_
root: ../data/camargo2021
