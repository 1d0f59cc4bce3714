name: compass_gait
description: Goswami, Thuilot and Espiau (1998) compass gait - m = 5 kg legs, m_H = 10 kg hip, a = b = 0.5 m, l = 1 m, slope 3 deg.
references: >
  A. Goswami, B. Thuilot, B. Espiau, "A study of the passive gait of a compass-like
  biped robot: symmetry and chaos", Int. J. Robotics Research 17(12), 1998.
  Parameters from its Table 1: leg masses as point masses at a = 0.5 m from the foot
  (b = 0.5 m from the hip), legs of length l = a + b = 1 m, hip mass 10 kg.
slope_deg: 3.0
nodes: [H, h1, c1, f1, h2, c2, f2]
elements:
  - {name: hip, type: R, nodes: [H], m: 10.0}
  - {name: leg_right, type: R, nodes: [h1, c1, f1], m: 5.0, J: 0.0, la: 0.5, lb: 0.5}
  - {name: hip_right, type: H, nodes: [H, h1]}
  - {name: leg_left, type: R, nodes: [h2, c2, f2], m: 5.0, J: 0.0, la: 0.5, lb: 0.5}
  - {name: hip_left, type: H, nodes: [H, h2]}
feet:
  - {name: right, node: f1}
  - {name: left, node: f2}
initial_fixin: right
actuators:
  - {name: hip_torque, kind: torque, node: h2, reaction: h1, limit: 20.0}
placing:
  ref: {node: f1, x: 0.0, y: 0.0}
  # a state just after heel strike on the 3 deg limit cycle (found with
  # `amputee-gym limit-cycle compass_gait`); angles from the slope normal
  chain:
    - {element: leg_right, from: f1, angle_deg: 15.5288}
    - {element: leg_left, from: h2, angle_deg: -15.5288}
  rates:
    leg_right: -1.09238
    leg_left: -0.37737
walker:
  hip_node: H
  torque_actuators: [hip_torque]
  symmetric: true
  legs: {right: [leg_right], left: [leg_left]}
  leg_length_m: 1.0
