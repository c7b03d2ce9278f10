# base_joint is a switch (true or false), not a number.
extends: ../../scenarios/paper_3d.yaml
components:
  finger2: {base_joint: 1}
