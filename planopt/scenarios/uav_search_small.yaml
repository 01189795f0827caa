# Tiny: for tests and quick looks (runs in well under a second).
kind: uav_search
name: small
seed: 0
steps: 30
world:
  grid: [12, 10]
  max_turn_deg: 45
  targets: {count: 2, speed_ratio: 0.3}
  uavs: {radar: 1, optical: 2}
  map: {prior: 0.5}             # the paper's gray area (the default is calibrated)
objective: {w_value: 1.0, w_potential: 5.0, w_coordination: 1.0}
solver: {name: greedy, horizon: 3, time_limit: 1.0}
