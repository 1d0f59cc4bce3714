# The double pendulum of amputee_gym/models/double_pendulum.yaml, written in the source
# program's numbered layout (docs/model_format.md, the source layout). Load it with `amputee_gym.model.load_model(path)`.
format: source
name: double_pendulum_source
nb_node: 6
#      type mat lon cg n1 n2 atta
elem:
  - [R,   1,  1,  2, 1, 3, 0]
  - [H,   0,  0,  0, 3, 4, 0]
  - [R,   1,  1,  5, 4, 6, 0]
#     m    J                   c  k
mat:
  - [1.0, 0.0833333333333333, 0, 0]
lon:
  - [0.5, 0.5]
fix:
  - [1, 1, 0.0]
  - [1, 2, 0.0]
ref: [1, 0.0, 0.0, 0.0]
#          elem from second angle_deg
position:
  - [1, 1, 0, 60.0]
  - [3, 4, 0, 30.0]
slope: 0.0
