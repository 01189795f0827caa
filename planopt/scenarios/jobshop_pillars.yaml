# The paper's job shop (3 robots, 2 rows of 3 machines, 3 needing, 50 steps) on a floor with a
# wall between the rows and two pillars: the shop the learned actors train on with obstacles
# (README: learned). A robot crossing between the rows goes round the wall's ends.
kind: robot_assignment
name: jobshop_pillars
seed: 0
episodes: 20
world:
  steps: 50
  robots: 3
  machines: {layout: rows, rows: 2, cols: 3, needing: 3}
  reward: spread
  priority_weight: 0.0
  starts: clear                     # no robot drawn inside a machine, the wall or a pillar
  machines_collide: true
  obstacles:
    - {rect: [-0.45, -0.04, 0.45, 0.04]}  # a wall between the rows, open at both ends
    - {disc: [-0.35, 0.75], radius: 0.07}
    - {disc: [0.35, -0.75], radius: 0.07}
solver: {name: hungarian, reassign_every: 0, controller: path, time_limit: 10.0, options: {}}
