# Simulated powered knee + ankle on the recorded thigh (closed loop with the controller).
# Segment inertia from body mass/height (Winter 2009 Table 4.1, Dempster 1955); see gaitexp.plant.prosthesis.
# Needs controller=virtual_constraint_pd (it supplies the PD law and the control period).
defaults:
  - /schema/plant/prosthesis@_here_
  - _self_
