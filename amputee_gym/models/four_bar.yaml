name: four_bar
description: A closed-loop four-bar linkage (crank 0.4 m, coupler 1.0 m, rocker 0.8 m, ground 1.0 m; Grashof crank-rocker).
references: Closed-form kinematics by circle intersection (Freudenstein); used as the kinematic oracle in tests.
# Uniform bars of 1 kg/m, J = m L^2 / 12. Ground pivots A = (0, 0) and D = (1, 0).
nodes: [A, cc, B, B2, cu, C2, C3, cr, D]
elements:
  - {name: crank, type: R, nodes: [A, cc, B], m: 0.4, J: 0.00533333333333333, la: 0.2, lb: 0.2}
  - {name: joint_B, type: H, nodes: [B, B2]}
  - {name: coupler, type: R, nodes: [B2, cu, C2], m: 1.0, J: 0.0833333333333333, la: 0.5, lb: 0.5}
  - {name: joint_C, type: H, nodes: [C2, C3]}
  - {name: rocker, type: R, nodes: [D, cr, C3], m: 0.8, J: 0.0426666666666667, la: 0.4, lb: 0.4}
fix:
  - {node: A, coord: x, value: 0.0}
  - {node: A, coord: y, value: 0.0}
  - {node: D, coord: x, value: 1.0}
  - {node: D, coord: y, value: 0.0}
placing:
  ref: {node: A, x: 0.0, y: 0.0}
  chain:
    # crank pointing up-right (B = A - 0.4 e(th)); the corrector closes the loop
    - {element: crank, from: A, angle_deg: 150.0}
    - {element: coupler, from: B2, angle_deg: 100.0}
    - {element: rocker, from: D, angle_deg: 160.0}
  rates:
    crank: 3.0
