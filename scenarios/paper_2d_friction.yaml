# The paper's 2-D simulation (Sec. V, Fig. 4) with real friction at the tips instead of rolling without
# slip: Coulomb contacts with mu_s = mu_k = 1.0 (finger pads: 0.5-1.5). Everything else is paper_2d.yaml.
# The tips start just touching (dx = 0, f = 0) while rolling would need tangential force, so both start
# in slip; scenarios/sweeps/friction_mu.yaml runs mu = 1.5, 1.0, 0.8, 0.5, friction_threshold.yaml bisects
# the smallest mu that keeps the grasp (results in docs/contact-modes.md). Contact modes: SoftTip's docstring.
# Each tip is judged against its own mu_s (the judgement's friction_limit applies to rolling tips).
extends: paper_2d.yaml
name: paper_2d_friction
description: "Paper Sec. V with Coulomb friction at both tips (mu_s = mu_k = 1.0): does the blind grasp hold?"

components:
  tip1:
    contact: coulomb                        # rolling (the paper's, default) | coulomb
    mu_s: 1.0                               # static friction coefficient
    mu_k: 1.0                               # kinetic friction coefficient (<= mu_s)
  tip2:
    contact: coulomb
    mu_s: 1.0
    mu_k: 1.0
