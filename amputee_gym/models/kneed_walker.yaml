name: kneed_walker
description: Hsu Chen (2007) kneed passive walker - L = 1 m, point masses m_H = 0.5, m_t = 0.5, m_s = 0.05 kg, knee locks, slope 0.0504 rad.
references: >
  V. F. Hsu Chen, "Passive dynamic walking with knees: a point foot model", M.Eng.
  thesis, MIT, 2007. Shank a1 = 0.375 m (centre from the foot), b1 = 0.125 m;
  thigh a2 = 0.175 m (centre from the knee), b2 = 0.325 m; masses as point masses.
  Knee strike and heel strike are plastic; the stance knee stays locked, the
  trailing knee is released at heel strike (McGeer 1990).
slope_rad: 0.0504
nodes: [H, h1, t1, k1, k1s, s1, f1, h2, t2, k2, k2s, s2, f2]
elements:
  - {name: hip, type: R, nodes: [H], m: 0.5}
  - {name: thigh_right, type: R, nodes: [h1, t1, k1], m: 0.5, J: 0.0, la: 0.325, lb: 0.175}
  - {name: shank_right, type: R, nodes: [k1s, s1, f1], m: 0.05, J: 0.0, la: 0.125, lb: 0.375}
  - {name: hip_right, type: H, nodes: [H, h1]}
  - {name: knee_right, type: H, nodes: [k1, k1s]}
  - {name: thigh_left, type: R, nodes: [h2, t2, k2], m: 0.5, J: 0.0, la: 0.325, lb: 0.175}
  - {name: shank_left, type: R, nodes: [k2s, s2, f2], m: 0.05, J: 0.0, la: 0.125, lb: 0.375}
  - {name: hip_left, type: H, nodes: [H, h2]}
  - {name: knee_left, type: H, nodes: [k2, k2s]}
feet:
  - {name: right, node: f1}
  - {name: left, node: f2}
unilateral:
  # knee flexion = theta_thigh - theta_shank >= 0; the lock is a multiplier
  # constraint with a plastic knee strike. With release_with it is a latch: held in
  # both directions while that foot is in stance, released when the foot lifts at
  # heel strike (Hsu Chen 2007, McGeer 1990)
  - {name: knee_lock_right, terms: [{node: t1, coord: theta, coeff: 1}, {node: s1, coord: theta, coeff: -1}],
     method: multiplier, violated_when: negative, release_with: right}
  - {name: knee_lock_left, terms: [{node: t2, coord: theta, coeff: 1}, {node: s2, coord: theta, coeff: -1}],
     method: multiplier, violated_when: negative, release_with: left}
actuators:
  - {name: hip_torque, kind: torque, node: h2, reaction: h1, limit: 2.0}
initial_fixin: right
initial_active: [knee_lock_right]
contact: {min_step_length_m: 0.1}
placing:
  ref: {node: f1, x: 0.0, y: 0.0}
  chain:
    - {element: shank_right, from: f1, angle_deg: 13.642}
    - {element: thigh_right, from: k1, angle_deg: 13.642}
    - {element: thigh_left, from: h2, angle_deg: -13.642}
    - {element: shank_left, from: k2s, angle_deg: -13.642}
  rates:
    shank_right: -1.1014
    thigh_right: -1.1014
    thigh_left: -0.0399
    shank_left: -0.0399
walker:
  hip_node: H
  torque_actuators: [hip_torque]
  symmetric: true
  legs: {right: [thigh_right, shank_right], left: [thigh_left, shank_left]}
  leg_length_m: 1.0
