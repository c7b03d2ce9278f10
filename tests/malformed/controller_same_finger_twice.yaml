# The law needs two different fingers; the same one twice must be named as such (not a size mismatch).
extends: ../../scenarios/paper_2d.yaml
components:
  controller: {fingers: [finger1, finger1]}
