# A larger shop: 10 robots, 30 machines in 5 rows of 6, 15 needing; tasks outnumber robots.
kind: robot_assignment
name: jobshop_large
seed: 0
episodes: 20
world:
  steps: 50
  robots: 10
  machines: {layout: rows, rows: 5, cols: 6, needing: 15}
  reward: spread
  machines_collide: true
solver: {name: hungarian, reassign_every: 10, time_limit: 10.0}
