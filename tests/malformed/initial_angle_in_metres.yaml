# A joint angle given as a length.
extends: ../../scenarios/paper_2d.yaml
initial:
  values:
    finger1.q: [-35 deg, 65 mm, 35 deg]
