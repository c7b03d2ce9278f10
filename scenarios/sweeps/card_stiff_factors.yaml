# Where does the thin card's 3-D grasp fail? One factor at a time around the stiff card
# (paper_3d_card_stiff.yaml: Tables III-IV tips and gains on the 1 mm, 1.333 g card): contact height
# over the card's mass centre (object.x[2] of the start; the scenario's 0.062588 m is 5 mm above it),
# the initial yaw (object.quat), both tips' stiffness k, the internal force f_d, the tips' spin model.
# The friction limit is off in effect (mu = 1e6; the paper's model is rolling: does the loop settle
# and keep contact?), 120 s horizons. The table in docs/derivation-3d.md sec. 8 and the comments of
# paper_3d_card_stiff.yaml come from this study (the roll swing and its e-folding time: the roll_*
# metrics). About 15 runs of 5-60 s each:
#   blindgrasp sweep scenarios/sweeps/card_stiff_factors.yaml -o out/card_stiff -j 2
name: card_stiff_factors
description: "paper_3d_card_stiff, one factor at a time: height, yaw, k, f_d, spin"
extends: ../paper_3d_card_stiff.yaml
set:
  simulation.stop_time: 120
  simulation.output_interval: 0.02
  simulation.on_contact_loss: stop
  judgement.friction_limit: 1.0e6
sampling: one_at_a_time
metrics: [min_normal_force, rest_friction_ratio, roll_swing, roll_efold, settling_time, wall_time]
axes:
  initial.values.object.x[2]: [0.057588, 0.059588, 0.067588]      # contacts 0, 2, 10 mm above the mass centre
  yaw:
    linked: [initial.values.object.quat]
    values: [[1.0, 0.0, 0.0, 0.0], [0.984807753, 0.0, 0.173648178, 0.0]]   # 0 and 20 deg
  k:
    linked: [tip1.k, tip2.k]
    values: [3.0e8, 1.0e8, 3.0e7, 3.0e5, 1.0e5]
  controller.f_d: [0.05, 0.03, 0.01]
  spin:
    linked: [tip1.spin, tip2.spin]
    values: [locked, free]
