# The smallest mu that holds the grasp (friction_threshold.yaml) as a curve over the object's mass M:
# one bisection per mass, run in parallel. Each boundary is that mass's own friction demand at rest
# (|lambda_1|/f_1 of the settled grasp, to the tolerance). Measured: the demand falls as the object
# gets heavier, mu = 0.352, 0.335, 0.319, 0.302 at M = 20, 30, 40, 50 g (f_d = 1 N, theta0 = -15 deg).
#   blindgrasp sweep scenarios/sweeps/friction_threshold_mass.yaml -o out/mu_M -j 2
name: friction_threshold_mass
description: "paper_2d_friction: the smallest mu that holds the grasp against the object's mass M"
extends: ../paper_2d_friction.yaml
set:
  simulation.stop_time: 6
axes:
  object.M: [0.02, 0.03, 0.04, 0.05]
  mu:
    linked: [tip1.mu_s, tip1.mu_k, tip2.mu_s, tip2.mu_k]
    lin: [0.1, 0.9]
find:
  axis: mu
  holds: converged
  tolerance: 1.0e-3
  max_runs: 12
