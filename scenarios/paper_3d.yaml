# The paper's 3-D simulation (Sec. VI, Fig. 5-6): Tables III-IV, a 5 mm plate of 6.667 g pinched by a
# planar 2-DOF finger (left) and a 3-DOF finger whose base joint q_20 turns its plane about the vertical.
#
# Choices the paper leaves open (derived and argued in docs/derivation-3d.md):
# - Geometry: finger 1's first joint at O = (0, 0, 0), finger 2's at O' = (L, 0, 0), L = 0.063 m;
#   x right, y down (gravity +y), z = x cross y. A joint angle of 0 hangs the link straight down;
#   finger 2 mirrors the planar joints' sense (handedness -1, eq. 6) as in 2-D.
# - Link lengths 0.040 m as printed (Table III). The printed inertias are those of solid cylinders of
#   radius r_0 = 5 mm and length 0.065 m (m (3 r_0^2 + l^2)/12 = 1.613e-5 and 1.254e-5 kg m^2, the
#   axial m r_0^2/2 = 5.625e-7 and 4.375e-7), so 0.065 m may be meant; we run both as printed
#   (with 0.065 m links the grasp settles as slowly: phi within 1.1e-4 rad over the last 40 s of 400 s).
# - Table III's I_xx (about the link axis) is SpatialFinger's I_Y; I_yy = I_zz are I_X and I_Z.
# - m_13 = 0.020 kg is read as the base-joint body of finger 2 (l_20 = 0: it never moves); only its
#   inertia about the vertical enters, taken as a 5 mm-radius cylinder's m r_0^2/2 = 2.5e-7 kg m^2.
# - The plate: l_1 = l_2 = 2.5 mm, h = 50 mm; its depth is not given: 20 mm (density 1.33 g/cm^3,
#   a PVC card's). Inertia of a box about its centre: I_X = M (h^2 + d^2)/12 (about the face normal),
#   I_Y = M (w^2 + d^2)/12 (about the height), I_Z = M (w^2 + h^2)/12 (the 2-D I), w = 5 mm.
# - Stiffness k = 3.0e9 N/m^2 run as printed (four orders above Table I's; 3e5 may be meant: with it
#   the grasp converges within 13 s); viscosity 1000 N s/m^2.
# - Gravity compensation ON (the law's g_i(q_i) of eq. 18): eq. (52) prints none. Without it the
#   grasp depends on the pose: from this one the fingers' weight presses the tips in, the mass
#   estimator takes up the fingers' weight (Delta M -> 0.054 kg, eight times the plate's mass,
#   f_i ~ 0.23 N for f_d = 0.1 N) and the roll still swings by 0.018 rad at 400 s; from fingers
#   standing nearly upright the card's tip 2 separates at t = 0 (docs/derivation-3d.md, sec. 7).
# - Spin about the contact normal: viscous (SoftTip3D's default: the torsional part of the viscous bed
#   that gives eq. 10, c_spin = c). Eq. (51) has no multiplier for it; with spin free the plate swings
#   about the line through the contacts without loss and never settles; locked adds a constraint moment
#   the law does not know. Viscous transmits nothing at rest, so eq. (51)'s equilibrium is unchanged.
# - Contacts 5 mm above the plate's mass centre (the paper does not say): through it the plate would
#   turn freely about the contact line (no restoring moment) and never settle.
# - Initial pose, at rest, tips just touching (Delta x_i = 0 as in 2-D): finger 1 at (-20, 75) deg,
#   finger 2 at q_20 = 0, q_21 = -20 deg (first link leaning out, away from the [A, D] singularity at
#   q_21 = 0, docs/derivation-2d.md sec. 8); the plate yawed 10 deg about the vertical (quat =
#   (cos 5, 0, sin 5, 0) deg: without a yaw every quantity stays in the plane z = 0 and the 3-D part
#   of eq. 51 is never excited), its mass centre in z = 0 and 5 mm below finger 1's tip centre:
#   y = l (cos 20 + cos 55) deg + 0.005 = 0.065531 m. The root-finder places the plate along x and
#   bends finger 2's second joint until both tips touch.
# - Measured (docs/derivation-3d.md sec. 8): converged, contact kept (f_i >= 0.098 N for t > 0),
#   Delta f_i -> -7.67e-3 N (paired to 2e-8 N), Delta lambda_Yi -> +-2.75e-3 N, Delta lambda_Zi ->
#   -+4.56e-2 N, Delta M -> 2.24e-3 kg, Delta N_0 -> 0.134 N; rest |lambda|/f = 0.58. 25-31 s to
#   integrate the 400 s (compiled DAE), the roll phi settling last (284 s).
name: paper_3d
description: "Paper Sec. VI: 3-D blind grasp, 5 mm plate (Tables III-IV)"

components:
  finger1:
    type: SpatialFinger                     # planar left finger, 2 DOF (e_1 = (1, 1), e_01 = 0)
    lengths: [0.040, 0.040]                 # l_11, l_12 [m]
    masses: [0.045, 0.035]                  # m_11, m_12 [kg]
    inertias: [[1.613e-5, 5.625e-7, 1.613e-5], [1.254e-5, 4.375e-7, 1.254e-5]]   # (I_X, I_Y, I_Z) [kg m^2]
    base: [0.0, 0.0, 0.0]
    handedness: 1
    base_joint: false
  finger2:
    type: SpatialFinger                     # q_20 about the vertical, then 2 planar links (e_2 = (0, 1, 1))
    lengths: [0.040, 0.040]                 # l_21, l_22 [m] (l_20 = 0)
    masses: [0.045, 0.035]                  # m_21, m_22 [kg]
    inertias: [[1.613e-5, 5.625e-7, 1.613e-5], [1.254e-5, 4.375e-7, 1.254e-5]]
    base: [0.063, 0.0, 0.0]                 # L = 0.063 m
    handedness: -1
    base_joint: true
    base_inertia: 2.5e-7                    # m_13 = 0.020 kg as a cylinder of r_0 = 5 mm [kg m^2]
  tip1:
    type: SoftTip3D
    r: 0.010                                # r_1 [m]
    k: 3.0e9                                # [N/m^2], as printed
    c: 1000.0                               # c_Delta1 [N s/m^2]
    alpha: 50.0                             # Baumgarte gain of the rolling constraints [1/s]
    spin: viscous
  tip2:
    type: SoftTip3D
    r: 0.010
    k: 3.0e9
    c: 1000.0
    alpha: 50.0
    spin: viscous
  object:
    type: RigidObject3D
    M: 6.667e-3                             # [kg]
    l1: 2.5e-3                              # [m], width 2 l = 5 mm
    l2: 2.5e-3
    h: 0.050
    depth: 0.020                            # not in the paper
    inertia: [1.6112e-6, 2.3613e-7, 1.4028e-6]   # box of 5 x 50 x 20 mm (I_X, I_Y, I_Z) [kg m^2]
  controller:
    type: BlindGraspController3D            # eqs. 52-56, Table IV
    fingers: [finger1, finger2]
    f_d: 0.100                              # [N]
    c: [0.006, 0.006]                       # c_i [N m s/rad]
    c_q20: 0.006
    gamma_M: 0.001
    gamma_N: [0.001, 0.001]
    gamma_N0: 0.001
    M_hat0: 0.0
    N_hat0: [0.0, 0.0, 0.0]                 # N^_1(0), N^_2(0), N^_0(0)
    gravity_compensation: true              # g_i(q_i) of eq. (18); see the header

connections:
  - [finger1.tip, tip1.frame_a]
  - [tip1.frame_b, object.surface1]
  - [finger2.tip, tip2.frame_a]
  - [tip2.frame_b, object.surface2]
  - [finger1.sensor, controller.sensor1]
  - [finger2.sensor, controller.sensor2]
  - [controller.torque1, finger1.torque]
  - [controller.torque2, finger2.torque]

initial:
  values:
    finger1.q: [-20 deg, 75 deg]
    finger2.q[1]: 0.0                       # q_20
    finger2.q[2]: -20 deg                   # q_21
    object.x[2]: 0.065531                   # 5 mm below the tip centres' height
    object.x[3]: 0.0
    object.quat: [0.9961946981, 0.0, 0.0871557427, 0.0]   # yawed 10 deg about the vertical
  free:
    object.x[1]: 0.0315
    finger2.q[3]: 75 deg
  conditions: [tip1.dx, tip2.dx]            # tips just touching at t = 0

simulation:
  stop_time: 400.0                          # the slowest mode, the plate's roll phi about the line through
                                            # the contacts, oscillates slowly (tens of seconds) and stays
                                            # within 1e-4 rad of its final value only from 284 s on
  output_interval: 0.02
  on_contact_loss: stop

cosimulation:                               # blindgrasp cosim (docs/cosim-3d.md)
  step: 1.0e-4                              # the held torques' critical step is 0.238 ms here, 0.260 ms for the
                                            # card (Gauss-Seidel; Jacobi 0.079 / 0.086 ms): an oscillation of the
                                            # mass estimate (eq. 53) at ~1490 rad/s, not the 2-D damping limit

solver:
  reltol: 1.0e-10
  abstol: 1.0e-12
  suppress_algebraic: true
  jit: true

judgement:
  friction_limit: 1.0
  friction_grace: 0.02
  window: 0.1
