# Rigid finger ends: the paper's 2-D scenario (paper_2d.yaml, Tables I-II) with both tips rigid
# hemispheres of the same radii (RigidTip: the limit k -> infinity of SoftTip, a holonomic constraint
# dx = 0 whose multiplier is the normal force, rolling as in the rigid-contact blind-grasp papers).
# `extends`: a component given another type keeps the base's values it also has (r, alpha) and drops
# the others (k and c are SoftTip's); r and alpha are written out here all the same.
# The start is the paper's: tips just touching (dx = 0, now also the constraint), everything at rest.
# A rigid tip that would have to pull (f reaches 0) separates for good: on_contact_loss: stop.
extends: paper_2d.yaml
name: paper_2d_rigid
description: "Paper Sec. V with rigid hemispherical finger ends (RigidTip), non-parallel object"

components:
  tip1: {type: RigidTip, r: 0.010, alpha: 50.0}   # r_1 [m]; Baumgarte gain [1/s] of dx = 0 and rolling
  tip2: {type: RigidTip, r: 0.020, alpha: 50.0}   # r_2 [m]
