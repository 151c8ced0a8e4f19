# Ronsse/Righetti adaptive-frequency oscillator pool on the thigh angle; 0 = heel strike via a per-mode offset.
defaults:
  - base_adaptive_oscillator
  - _self_
