# Where does the paper's 2-D grasp work? Both tips' stiffness k (linked: the tips are alike) against the
# object's mass M, 8 x 8 cases on a 5 s horizon; everything else is paper_2d.yaml (Tables I-II).
#   blindgrasp sweep scenarios/sweeps/paper_2d_stiffness_mass.yaml -o out/k_M -j 2
# Measured (docs/sweeps.md): contact kept everywhere; converged for every k >= 7.2e4 N/m^2 at every mass,
# not settled within 5 s for k = 1e4 and 2.7e4; settling 2.4-3.0 s for k >= 1.9e5, 3.7-5.0 s at 7.2e4.
name: paper_2d_stiffness_mass
description: "paper_2d: tip stiffness k (both tips) against object mass M"
extends: ../paper_2d.yaml
axes:
  k:
    linked: [tip1.k, tip2.k]
    log: [1.0e4, 1.0e7]
    n: 8
  object.M: {lin: [0.01, 0.08], n: 8}
