# A shop floor with a wall and pillars: 6 robots serve 8 of 10 machines in sequence, driving
# along shortest paths around the wall (its door is on the right) with reciprocal velocity
# obstacles between robots.
kind: robot_assignment
name: jobshop_obstacles
seed: 0
episodes: 20
world:
  steps: 80
  robots: 6
  machines: {layout: rows, rows: 2, cols: 5, needing: 8}
  reward: spread
  starts: clear
  serve: sequence
  cost: path
  obstacles:
    - {rect: [-1.3, -0.05, 0.45, 0.05]}   # a wall across the floor, open on the right
    - {rect: [-0.25, 0.7, 0.25, 0.8]}     # a rack
    - {disc: [0.6, -0.75], radius: 0.08}  # pillars
    - {disc: [-0.6, 0.25], radius: 0.08}
  machines_collide: true
solver: {name: hungarian, reassign_every: 10, controller: path, time_limit: 10.0}
