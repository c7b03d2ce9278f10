# Both fingers with a base joint: the 3-D law has one base-joint estimator N_0.
extends: ../../scenarios/paper_3d.yaml
components:
  finger1: {base_joint: true}
