# The paper's thin card with softened tips (Sec. VI, Tables V-VI, Fig. 7): k = 1.0e5 N/m^2,
# c_Delta = 300 N s/m^2, f_d = 0.010 N; everything else as paper_3d_card_stiff.yaml.
name: paper_3d_card
description: "Paper Sec. VI: 3-D blind grasp, 1 mm card with softened tips (Tables V-VI)"
extends: paper_3d_card_stiff.yaml

components:
  tip1: {k: 1.0e5, c: 300.0}                # Table V [N/m^2], [N s/m^2]
  tip2: {k: 1.0e5, c: 300.0}
  controller:
    f_d: 0.010                              # Table VI [N]

simulation:
  stop_time: 60.0                           # every quantity within its band after ~45 s
  output_interval: 0.01

judgement:                                  # bands ten times tighter than paper_3d's: f_d and the weight are
  tolerances:                               # ten and five times smaller (forces 0.1 % of f_d)
    delta_f1: 1.0e-5
    delta_f2: 1.0e-5
    delta_lambdaY1: 1.0e-5
    delta_lambdaY2: 1.0e-5
    delta_lambdaZ1: 1.0e-5
    delta_lambdaZ2: 1.0e-5
    delta_N1: 1.0e-5
    delta_N2: 1.0e-5
    delta_N0: 1.0e-5
    pair_f: 1.0e-5
    pair_lambdaY: 1.0e-5
    pair_lambdaZ: 1.0e-5
    delta_M: 1.0e-6
    S_Y: 1.0e-7
    S_Z: 1.0e-7
