# The paper's thin card (Sec. VI, second case): width 1 mm, 1.333 g, with Table III's tips and
# Table IV's gains, which the paper reports "did not converge". Everything else as paper_3d.yaml.
#
# Choices (docs/derivation-3d.md):
# - The card: l_1 = l_2 = 0.5 mm, h = 50 mm, depth 20 mm as paper_3d's plate (density 1.33 g/cm^3,
#   the paper's two objects have the same density and outline: 6.667 g / 5 mm = 1.333 g / 1 mm);
#   box inertias I_X = M (h^2 + d^2)/12, I_Y = M (w^2 + d^2)/12, I_Z = M (w^2 + h^2)/12, w = 1 mm.
# - Initial pose: finger 1 at (-20, 80) deg (the thinner card needs the tips 4 mm closer), contacts
#   5 mm above the card's mass centre: y = l (cos 20 + cos 60) deg + 0.005 = 0.062588 m; yawed 10 deg.
#
# Finding (scenarios/sweeps/card_stiff_factors.yaml; docs/derivation-3d.md sec. 8): contact is kept (f_i >=
# 0.10 N once loaded) but the card does not settle on any horizon a figure would show. It keeps a
# roll swing about the line through the contacts (a pendulum, period 0.48 s) whose peak-to-peak
# decays from 0.15 to 0.085 rad over 300 s: an e-folding time tau of ~550 s (judged: not_settled).
# The paper's "did not converge" and the independent model's "converges" both read this slow decay.
# One factor at a time: tau falls smoothly with k (95 s at 3e8, 34 s at 1e8, 10 s at 3e7 N/m^2) and
# with f_d (239 s at 0.05 N, 89 s at 0.03 N, 12 s at 0.01 N); it stays slow with the contacts 2 or
# 10 mm above the mass centre (919 s, 247 s) and with free spin (1190 s); through the mass centre
# (0 mm) the card turns over and over; without an initial yaw nothing excites the roll and the card
# converges. The softened card (paper_3d_card) converges in every variant but a 20 deg yaw (still
# swinging at 120 s, tau = 82 s) and locked spin (which over-constrains this finger pair: tip 2
# separates, in both cards). So the stiff card fails where Table III's k = 3e9 meets Table IV's
# f_d = 0.1 N and the start excites the roll; either of the paper's two changes alone suffices.
name: paper_3d_card_stiff
description: "Paper Sec. VI: 3-D blind grasp, 1 mm card with Table III-IV tips and gains"
extends: paper_3d.yaml

components:
  object:
    M: 1.333e-3                             # [kg]
    l1: 0.5e-3                              # [m], width 2 l = 1 mm
    l2: 0.5e-3
    inertia: [3.2214e-7, 4.4544e-8, 2.7782e-7]   # box of 1 x 50 x 20 mm (I_X, I_Y, I_Z) [kg m^2]

initial:
  values:
    finger1.q: [-20 deg, 80 deg]
    finger2.q[1]: 0.0
    finger2.q[2]: -20 deg
    object.x[2]: 0.062588
    object.x[3]: 0.0
    object.quat: [0.9961946981, 0.0, 0.0871557427, 0.0]   # yawed 10 deg, as paper_3d
  free:
    object.x[1]: 0.0315
    finger2.q[3]: 80 deg

simulation:
  stop_time: 300.0                          # long enough to measure the roll swing's decay (see the header)
  output_interval: 0.02
