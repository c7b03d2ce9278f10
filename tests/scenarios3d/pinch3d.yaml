# A small 3-D pinch for the face's tests (tests/test_cli3d.py): the paper's Sec. VI pair (a planar
# 2-link finger on the left, a finger with a base joint q_20 about the vertical on the right), a
# 5 mm plate of 6.667 g (Table III), the softened tips of Table V, Table IV's gains with gravity
# compensation, a short horizon. Not an acceptance case (scenarios/paper_3d*.yaml are): it only
# has to run quickly and keep its contacts, so that the outputs of a 3-D run can be checked.
# - Links 0.065 m (the length Table III's inertias fit); inertia triples (I_X, I_Y, I_Z) with
#   Table III's I_xx (about the link axis) as I_Y.
# - Plate inertia of a uniform 5 mm x 50 mm x 30 mm plate: I_X = M (h^2 + d^2)/12, ...
# - Tips start just touching, 5 mm above the plate's mass centre; the root-finder places the plate
#   sideways and bends finger 2's last joint.
name: pinch3d
description: "Test pinch in 3-D: planar finger + base-joint finger, 5 mm plate"

components:
  finger1:
    type: SpatialFinger
    lengths: [0.065, 0.065]
    masses: [0.045, 0.035]
    inertias: [[1.613e-5, 5.625e-7, 1.613e-5], [1.254e-5, 4.375e-7, 1.254e-5]]
    base: [0.0, 0.0, 0.0]
    handedness: 1
  finger2:
    type: SpatialFinger
    lengths: [0.065, 0.065]
    masses: [0.045, 0.035]
    inertias: [[1.613e-5, 5.625e-7, 1.613e-5], [1.254e-5, 4.375e-7, 1.254e-5]]
    base: [0.063, 0.0, 0.0]
    handedness: -1
    base_joint: true
    base_inertia: 1.0e-6
  tip1: {type: SoftTip3D, r: 0.010, k: 1.0e5, c: 300.0, alpha: 50.0}
  tip2: {type: SoftTip3D, r: 0.010, k: 1.0e5, c: 300.0, alpha: 50.0}
  object:
    type: RigidObject3D
    M: 6.667e-3
    inertia: [1.889e-6, 5.139e-7, 1.403e-6]
    l1: 2.5e-3
    l2: 2.5e-3
    h: 0.050
    depth: 0.030
  controller:
    type: BlindGraspController3D
    fingers: [finger1, finger2]
    f_d: 0.1
    c: [0.006, 0.006]
    c_q20: 0.006
    gamma_M: 0.001
    gamma_N: [0.001, 0.001]
    gamma_N0: 0.001
    gravity_compensation: true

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
    finger1.q: [-20 deg, 60 deg]
    finger2.q[1]: 4 deg                     # q_20: the right finger's plane turned about the vertical
    finger2.q[2]: -20 deg
    object.x[2]: 0.116
    object.x[3]: 0.0
    object.quat: [1.0, 0.0, 0.0, 0.0]
  free:
    object.x[1]: 0.0315
    finger2.q[3]: 60 deg
  conditions: [tip1.dx, tip2.dx]

simulation:
  stop_time: 0.2
  output_interval: 0.002

solver:
  jit: false
