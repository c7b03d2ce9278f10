# Soft against rigid finger ends (the paper's introduction: with rigid ends "a stability region of grasp
# of a thin and light object becomes narrow in its margin", with soft ends "any thinner objects ... can
# be grasped securely with a larger stability margin"). The object's width w = l1 + l2 (l1 = l2, linked)
# from 1 to 26 mm against its mass M from 1 to 40 g, for the paper's soft tips (Table I) and for rigid
# hemispheres of the same radii (RigidTip); everything else is paper_2d.yaml (Tables I-II, theta0 = -15 deg).
#   blindgrasp sweep scenarios/sweeps/width_soft_vs_rigid.yaml -o out/wsr -j 2
# Choices:
# - The start is the paper's (at rest, tips just touching: dx = 0), with each contact point at the centre
#   of its face whatever the width: finger 1 keeps paper_2d's pose, the root-finder places the object
#   (x, y) and bends both joints of finger 2 (conditions tipK.dx = 0, tipK.Y = 0). paper_2d's own start
#   (object height and finger 2's first joint fixed) puts tip 2 beyond the face's edge at w = 1 and 4 mm.
# - The inertia follows the mass and the width as a rectangle's: I = M (w^2 + h^2) / 12 (derived:),
#   Table I's 1.248e-5 kg m^2 at its own 40 g, 36 mm x 50 mm.
# - 20 s horizon: thin objects settle slowly (theta_efold, the e-folding time of theta's motion, is the
#   slowest mode: the inverse of the stability margin), judged over the last 10 % as in paper_2d.
# Measured (docs/rigid-tip.md): soft tips settle 40 of the 42 objects within 20 s, rigid tips 38 (they differ
# at w = 1 mm, 9 g and 1.7 mm, 40 g); theta's e-folding time 0.6-0.8 s for w >= 5 mm, up to 12-14 s at 1 mm, 40 g.
name: width_soft_vs_rigid
description: "paper_2d: object width and mass against the outcome, soft (Table I) and rigid tips"
extends: ../paper_2d.yaml
set:
  simulation.stop_time: 20.0
  initial.values:
    finger1.q: [-35 deg, 65 deg, 35 deg]
    object.theta: 0.0
  initial.free:                                        # solved so that the conditions hold; guesses
    object.x[1]: 0.03
    object.x[2]: 0.10
    finger2.q[1]: -40 deg
    finger2.q[2]: 60 deg
  initial.conditions: [tip1.dx, tip2.dx, tip1.Y, tip2.Y]
axes:
  tips:
    variants:
      soft: {}                                         # paper_2d's SoftTips (k = 3e5 N/m^2, c = 1000 / 500)
      rigid:                                           # rigid hemispheres, the same radii
        tip1: {type: RigidTip, r: 0.010, alpha: 50.0}
        tip2: {type: RigidTip, r: 0.020, alpha: 50.0}
  half_width:                                          # l1 = l2 = w/2: w = 1, 1.7, 3.0, 5.1, 8.8, 15, 26 mm
    linked: [object.l1, object.l2]
    log: [0.0005, 0.013]
    n: 7
  object.M: {log: [0.001, 0.04], n: 6}                 # 1, 2.1, 4.4, 9.1, 19, 40 g
derived:                                               # per case, from the case's values (w = l1 + l2)
  object.I: "{object.M} * (({object.l1} + {object.l2})**2 + {object.h}**2) / 12"
