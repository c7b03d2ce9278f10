# A 2-D SoftTip between a SpatialFinger (Frame3D tip) and a RigidObject3D: the port types differ.
extends: ../../scenarios/paper_3d.yaml
components:
  tip1: {type: SoftTip, spin: null}
