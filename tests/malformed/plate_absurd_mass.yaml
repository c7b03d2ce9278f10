# A plate of 1e300 kg: physical, but absurd for a hand.
extends: ../../scenarios/paper_3d.yaml
components:
  object: {M: 1.0e300}
