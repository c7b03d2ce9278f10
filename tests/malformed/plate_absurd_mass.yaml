# A plate of 1e300 kg: physical, but absurd for a hand.
extends: ../scenarios3d/pinch3d.yaml
components:
  object: {M: 1.0e300}
