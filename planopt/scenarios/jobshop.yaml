# The Att-Sched paper's job shop: 3 robots, 6 machines in 2 rows of 3, 3 of them need
# material (drawn per episode, with random priorities summing to 1), 50 steps.
kind: robot_assignment
name: jobshop
seed: 0
episodes: 20
world:
  steps: 50
  robots: 3                         # random starts on [-1, 1]^2
  machines: {layout: rows, rows: 2, cols: 3, needing: 3}
  reward: spread                    # or: paper
  priority_weight: 0.0
  machines_collide: true
solver: {name: hungarian, reassign_every: 0, time_limit: 10.0, options: {}}
