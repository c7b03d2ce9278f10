# The paper's thin card with softened tips (Sec. VI, Tables V-VI, Fig. 7): k = 1.0e5 N/m^2,
# c_Delta = 300 N s/m^2, f_d = 0.010 N; everything else as paper_3d_card_stiff.yaml.
#
# Measured (docs/derivation-3d.md sec. 8): the rolling model converges (every band below met from
# 22 s on; ~0.6 s of wall time), contact kept (f_i >= 5.5e-3 N after 0.5 s), Delta f_i -> -4.57e-3 N,
# Delta lambda_Yi -> +-9.79e-4 N, Delta lambda_Zi -> -+1.38e-2 N, Delta M -> 1.64e-3 kg,
# Delta N_0 -> 4.40e-2 N. But its rest state needs |lambda|/f = 3.0 (the weight and a shear along the
# depth on a normal force below f_d; 0.86 without the initial yaw), and the start needs more for
# ~0.2 s (the tips start unloaded while the rolling constraints carry the weight): judged with the
# friction limit mu = 1 of paper_3d the outcome is friction_exceeded, i.e. a real pad would slip.
# We keep mu = 1 (the judgement of every scenario) and report it.
name: paper_3d_card
description: "Paper Sec. VI: 3-D blind grasp, 1 mm card with softened tips (Tables V-VI)"
extends: paper_3d_card_stiff.yaml

components:
  tip1: {k: 1.0e5, c: 300.0}                # Table V [N/m^2], [N s/m^2]
  tip2: {k: 1.0e5, c: 300.0}
  controller:
    f_d: 0.010                              # Table VI [N]

simulation:
  stop_time: 60.0                           # every quantity within its band from 22 s on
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
