# Large: 16 UAVs over 100x100 for 20 targets.
kind: uav_search
name: large
seed: 0
steps: 400
world:
  grid: [100, 100]
  max_turn_deg: 45
  targets: {count: 20, speed_ratio: 0.5}
  uavs: {radar: 8, optical: 8}
  map: {prior: 0.5}             # the paper's gray area (the default is calibrated)
solver: {name: greedy, horizon: 4, time_limit: 10.0}
