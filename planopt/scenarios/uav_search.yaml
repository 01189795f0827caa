# The README default: 8 heterogeneous UAVs search a 50x50 gray area for 8 moving targets.
kind: uav_search
name: default
seed: 0
steps: 200                       # UAV steps in the episode
world:
  grid: [50, 50]                 # Lx, Ly cells
  max_turn_deg: 45
  targets: {count: 8, speed_ratio: 0.5}
  uav_types:
    radar:   {footprint_radius: 2, p_detect: 0.7,  p_false: 0.15, weights: [0.5, 1.0, 0.5]}
    optical: {footprint_radius: 1, p_detect: 0.95, p_false: 0.02, weights: [1.5, 0.3, 0.5]}
  uavs: {radar: 4, optical: 4}   # spread along the bottom edge, facing north
  map:
    prior: 0.5                   # no prior intelligence
    confirm: 0.95
    tau: 0.95
    pheromone: {grow: 0.02, deposit: 0.5, diffusion: 0.1}
objective: {w_value: 1.0, w_potential: 5.0, w_coordination: 1.0, swarm_weights: [1.0, 1.0, 0.5]}
solver: {name: greedy, horizon: 4, time_limit: 2.0, options: {}}
