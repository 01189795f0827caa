# The paper's gray area: the default scenario with no prior intelligence (p0 = 0.5 on the
# world's map), so one optical false positive on an unobserved cell declares. The planner
# keeps its own calibrated belief (solver.belief) and is charged for such looks.
# The paper's planner on its own J: --set objective.mode=paper --set objective.w_potential=5
# --set solver.belief=world (as in scenarios/suites/search.yaml).
kind: uav_search
name: gray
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
    prior: 0.5                   # no prior intelligence (the paper's gray area)
    confirm: 0.95
    tau: 0.95
    pheromone: {grow: 0.02, deposit: 0.5, diffusion: 0.1}
objective:
  mode: confirm                  # paper: J as in IM-CSPH; confirm: J + the cue-and-confirm term
  w_value: 1.0
  w_potential: 1.0               # the paper's 5 pulls optical UAVs away from their suspects
  w_coordination: 1.0
  swarm_weights: [1.0, 1.0, 0.5]
  confirm:                       # tuned on seeds 0-89 (README: cue and confirm)
    w_hold: 1000.0
    w_reach: 300.0
    w_look: [2000.0, 200.0]
    suspect_factor: 10.0
    # hand-offs to the optical UAVs only (the schema's default): radars holding suspects in
    # the gray area make risky looks (on seeds 30-89: 3.75 false alarms against 3.47)
    # charge per expected false alarm of a risky look (one false positive would declare on
    # the world's map). On seeds 0-89: 1000 -> 5.50 captured / 3.34 false alarms, 3000 ->
    # 5.50 / 3.24, 5000 -> 5.40 / 3.08, 10000 -> 5.44 / 2.89, 20000 -> 5.16 / 2.63
    w_false_alarm: 10000.0
    # the paper's (p, chi, s) weights of V and JC assume a gray map (p near 0.5); the planner's
    # calibrated belief has p 156x smaller, so p is weighted x500 and chi halved. Chosen
    # on the calibrated map (seeds 0-99, fresh sensor noise), then checked here: +0.56 and
    # +0.68 captured on two fresh streams (README: cue and confirm)
    value_scale: [500.0, 0.5, 1.0]
solver: {name: greedy, horizon: 4, time_limit: 2.0, belief: calibrated, options: {}}
