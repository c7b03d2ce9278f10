# A unit the files do not know (nor the parameter's own, N/m2).
extends: ../../scenarios/paper_2d.yaml
components:
  tip1: {k: 3.0e5 N/mm2}
