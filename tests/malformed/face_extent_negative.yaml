# A face's own extent (h2: face 2 shorter than the object's height h) must be a length > 0.
extends: ../../scenarios/paper_2d.yaml
components:
  object: {h2: -0.02}
