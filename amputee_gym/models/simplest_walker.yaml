name: simplest_walker
description: Garcia, Chatterjee, Ruina and Coleman (1998) simplest walking model - 1 kg hip, massless 1 m legs, 1 g point feet, slope 0.009 rad.
references: >
  M. Garcia, A. Chatterjee, A. Ruina, M. Coleman, "The simplest walking model:
  stability, complexity, and scaling", ASME J. Biomech. Eng. 120, 1998. The limit
  limit cycle at gamma = 0.009: theta = 0.20031, theta' = -0.19983, phi = 0.40062,
  phi' = -0.01580 just after heel strike (time in units of sqrt(l/g)), eq. (4) for
  the heel strike. Here beta = m_foot / M_hip = 1e-3 stands in for beta -> 0.
slope_rad: 0.009
nodes: [H, h1, c1, f1, h2, c2, f2]
elements:
  - {name: hip, type: R, nodes: [H], m: 1.0}
  - {name: leg_right, type: R, nodes: [h1, c1, f1], m: 0.0, J: 0.0, la: 0.5, lb: 0.5}
  - {name: foot_right, type: R, nodes: [f1], m: 0.001}
  - {name: hip_right, type: H, nodes: [H, h1]}
  - {name: leg_left, type: R, nodes: [h2, c2, f2], m: 0.0, J: 0.0, la: 0.5, lb: 0.5}
  - {name: foot_left, type: R, nodes: [f2], m: 0.001}
  - {name: hip_left, type: H, nodes: [H, h2]}
feet:
  - {name: right, node: f1}
  - {name: left, node: f2}
initial_fixin: right
contact: {min_step_length_m: 0.1}
placing:
  ref: {node: f1, x: 0.0, y: 0.0}
  # Garcia's fixed point: stance angle theta, swing leg at theta - phi; rates scaled
  # by sqrt(g/l) = 3.1321 1/s
  chain:
    - {element: leg_right, from: f1, angle_deg: 11.4769}
    - {element: leg_left, from: h2, angle_deg: -11.4769}
  rates:
    leg_right: -0.62589
    leg_left: -0.57638
walker:
  hip_node: H
  symmetric: true
  legs: {right: [leg_right, foot_right], left: [leg_left, foot_left]}
  leg_length_m: 1.0
