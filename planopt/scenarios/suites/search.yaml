# The cue-and-confirm comparison (reports/search/): the paper's IM-CSPH greedy on its own J
# against the cue-and-confirm planner (greedy and milp windows, lp; greedy and milp also at
# w_coordination 0.5, where exact windows capture as much as greedy), simple baselines and the
# oracle that knows the targets, on the calibrated default map and the paper's gray area.
#   planopt report scenarios/suites/search.yaml --out reports/search
# Seeds 100-129: the planner's weights were tuned on seeds 0-99 only.
name: search
title: "planopt: can the planners find the targets? IM-CSPH greedy vs cue and confirm"
description: >-
  Every planner flies the same 8 UAVs (4 radar, 4 optical) for 200 steps on a 50x50 grid
  with 8 moving targets (q = 0.5). "calibrated": the world's prior is targets / cells;
  "gray": the paper's gray area (p0 = 0.5), where one optical false positive on an
  unobserved cell declares. Paired differences are taken against the paper's greedy on the
  same seeds (same target motion). oracle is told the true target cells: the ceiling.
seeds: [100, 101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113, 114, 115, 116,
        117, 118, 119, 120, 121, 122, 123, 124, 125, 126, 127, 128, 129]
solvers:
  uav_search:
    - name: greedy
      label: greedy (paper J)
      overrides: &paper {objective.mode: paper, objective.w_potential: 5.0, solver.belief: world}
    - {name: greedy, label: cue-confirm (greedy)}
    - {name: milp, label: cue-confirm (milp), time_limit: 1.0}
    # exact JC at weight 1 spreads the team; at 0.5 exact windows pay (chosen on seeds 0-29
    # against 0, checked on 0-89)
    - {name: milp, label: "cue-confirm (milp, wC 0.5)", time_limit: 1.0,
       overrides: {objective.w_coordination: 0.5}}
    - {name: greedy, label: "cue-confirm (greedy, wC 0.5)",
       overrides: {objective.w_coordination: 0.5}}
    - {name: lp, label: cue-confirm (lp), time_limit: 1.0}
    - {name: greedy1, overrides: *paper}
    - {name: sweep, overrides: *paper}
    - {name: random, overrides: *paper}
    - {name: oracle, overrides: *paper}
scenarios:
  - scenario: ../uav_search.yaml
    label: calibrated
    baseline: [greedy (paper J), cue-confirm (greedy)]
  - scenario: ../uav_search_gray.yaml
    label: gray
    baseline: [greedy (paper J), cue-confirm (greedy)]
