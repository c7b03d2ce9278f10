# The smallest friction coefficient that holds the paper's 2-D grasp (paper_2d_friction.yaml: Coulomb
# tips, mu_s = mu_k = mu on both), by bisection to 1e-4 in 14 runs. "Holds": the run's judged outcome
# is converged (contact kept, every paper quantity settled over the last 10 % of the 6 s horizon; a tip
# that still creeps at 6 s leaves Delta N_i moving). The answer is the grasp's own friction demand at
# rest, |lambda_1|/f_1 of the settled grasp (the rest_friction_ratio column): docs/contact-modes.md.
#   blindgrasp sweep scenarios/sweeps/friction_threshold.yaml -o out/mu
name: friction_threshold
description: "paper_2d_friction: the smallest mu (both tips, mu_s = mu_k) that holds the grasp"
extends: ../paper_2d_friction.yaml
set:
  simulation.stop_time: 6
axes:
  mu:
    linked: [tip1.mu_s, tip1.mu_k, tip2.mu_s, tip2.mu_k]
    lin: [0.3, 0.7]
find:
  axis: mu
  holds: converged
  tolerance: 1.0e-4
  max_runs: 14
