# SpatialFinger inertias given as the 2-D scalars, not one triple [I_X, I_Y, I_Z] per link.
extends: ../../scenarios/paper_3d.yaml
components:
  finger1: {inertias: [1.613e-5, 1.254e-5]}
