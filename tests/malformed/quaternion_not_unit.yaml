# The plate's initial quaternion is not of unit length.
extends: ../../scenarios/paper_3d.yaml
initial:
  values:
    object.quat: [1.0, 0.0, 0.2, 0.0]
