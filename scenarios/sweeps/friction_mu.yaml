# The paper's grasp with real friction at pad-like coefficients (docs/contact-modes.md, first table):
# paper_2d_friction.yaml with mu_s = mu_k = mu on both tips, 6 s. Compare with the rolling (paper)
# model: `blindgrasp run scenarios/paper_2d.yaml -o out/rolling --set simulation.stop_time=6`.
#   blindgrasp sweep scenarios/sweeps/friction_mu.yaml -o out/friction
name: friction_mu
description: "paper_2d_friction at mu = 1.5, 1.0, 0.8, 0.5: slip at the start, then does the grasp settle?"
extends: ../paper_2d_friction.yaml
set:
  simulation.stop_time: 6
axes:
  mu:
    linked: [tip1.mu_s, tip1.mu_k, tip2.mu_s, tip2.mu_k]
    values: [1.5, 1.0, 0.8, 0.5]
