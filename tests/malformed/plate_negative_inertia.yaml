# A negative principal inertia of the plate is not physical.
extends: ../../scenarios/paper_3d.yaml
components:
  object: {inertia: [-1.889e-6, 5.139e-7, 1.403e-6]}
