# Ronsse/Righetti adaptive-frequency oscillator pool on the thigh angle; 0 = heel strike via a per-mode offset.
defaults:
  - /schema/estimator/adaptive_oscillator@_here_
  - _self_
