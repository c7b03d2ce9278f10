# The smallest mu that holds the grasp (friction_threshold.yaml) as a curve over the object's mass M:
# one bisection per mass, run in parallel. A heavier object loads the inclined faces (theta0 = -15 deg)
# more tangentially, so the grasp at rest needs more friction.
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
