name: pendulum
description: The source's test model (physics.md §3) - a 1 kg point mass 1 m from a fixed pivot (a bar with J = 0).
references: Source chapter 4, §4.2 (M = m l^2, f = m g l sin θ).
# Bar of mass m = 1 kg, length 2 m: pivot a, centre c at 1 m, tip b.
nodes: [a, c, b]
elements:
  - {name: bar, type: R, nodes: [a, c, b], m: 1.0, J: 0.0, la: 1.0, lb: 1.0}
fix:
  - {node: a, coord: x, value: 0.0}
  - {node: a, coord: y, value: 0.0}
placing:
  ref: {node: a, x: 0.0, y: 0.0}
  chain:
    - {element: bar, from: a, angle_deg: 170.0}
