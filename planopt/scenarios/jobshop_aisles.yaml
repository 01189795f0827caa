# The large shop (10 robots, 30 machines, 15 needing) laid out as a shop floor: 3 lines of
# 10 machines, 0.16 apart along a line, with two-lane aisles (0.7 clear) between the lines.
# Robots start clear of the machines, serve every needing machine in sequence (routes on
# shortest-path travel distances) and drive along the paths, avoiding each other.
kind: robot_assignment
name: jobshop_aisles
seed: 0
episodes: 20
world:
  steps: 50
  robots: 10
  machines: {layout: rows, rows: 3, cols: 10, needing: 15, aisle: 0.7, spacing: 0.16}
  reward: spread
  starts: clear
  serve: sequence
  cost: path
  machines_collide: true
solver: {name: hungarian, reassign_every: 10, controller: path, time_limit: 10.0}
