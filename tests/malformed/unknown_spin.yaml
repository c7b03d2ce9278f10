# An unknown choice of the moment about the contact normal.
extends: ../scenarios3d/pinch3d.yaml
components:
  tip2: {spin: stiff}
