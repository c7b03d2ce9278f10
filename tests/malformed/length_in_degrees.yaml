# A link length given in degrees: a value with a unit must have the parameter's dimension.
extends: ../../scenarios/paper_2d.yaml
components:
  finger1: {lengths: [65 deg, 0.039, 0.026]}
