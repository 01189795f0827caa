# A user's own shop floor: robots and machines placed explicitly (arena units, [-1, 1]^2).
# Which machines need material, and how urgently, is fixed too; priorities of the needing
# machines are normalised to sum 1. Only the physics varies between episodes (it does not:
# every episode is the same here, so one is enough).
kind: robot_assignment
name: jobshop_fixed
seed: 0
episodes: 1
world:
  steps: 50
  robots: [[-0.9, -0.9], [0.0, -0.9], [0.9, -0.9]]   # a charging bay along the bottom
  machines:
    - {pos: [-0.6, 0.2], needs: true, priority: 3}
    - {pos: [0.0, 0.2], needs: false}
    - {pos: [0.6, 0.2], needs: true, priority: 1}
    - {pos: [-0.6, 0.7], needs: false}
    - {pos: [0.0, 0.7], needs: true, priority: 2}
    - {pos: [0.6, 0.7], needs: false}
  reward: spread
  machines_collide: true
solver:
  name: milp
  controller: avoid                  # steer around the machines in the way, press on its own
  options: {forbidden: [[0, 4]]}     # robot 0 cannot reach the machine at (0, 0.7)
