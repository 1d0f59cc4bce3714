name: double_pendulum
description: The source's second test model - two uniform bars (1 kg, 1 m) hinged in a chain on a fixed pivot.
references: Source chapter 4, §4.2 and §4.3 (test models).
# Each bar: m = 1 kg, length 1 m, centre in the middle, J = m L^2 / 12.
nodes: [a1, c1, b1, a2, c2, b2]
elements:
  - {name: upper, type: R, nodes: [a1, c1, b1], m: 1.0, J: 0.0833333333333333, la: 0.5, lb: 0.5}
  - {name: elbow, type: H, nodes: [b1, a2]}
  - {name: lower, type: R, nodes: [a2, c2, b2], m: 1.0, J: 0.0833333333333333, la: 0.5, lb: 0.5}
fix:
  - {node: a1, coord: x, value: 0.0}
  - {node: a1, coord: y, value: 0.0}
placing:
  ref: {node: a1, x: 0.0, y: 0.0}
  chain:
    - {element: upper, from: a1, angle_deg: 60.0}
    - {element: lower, from: a2, angle_deg: 30.0}
