# base_joint is a switch (true or false), not a number.
extends: ../scenarios3d/pinch3d.yaml
components:
  finger2: {base_joint: 1}
