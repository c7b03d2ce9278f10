# The plate's initial quaternion is not of unit length.
extends: ../scenarios3d/pinch3d.yaml
initial:
  values:
    object.quat: [1.0, 0.0, 0.2, 0.0]
