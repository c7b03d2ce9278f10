# An unknown choice of the moment about the contact normal.
extends: ../../scenarios/paper_3d.yaml
components:
  tip2: {spin: stiff}
