# A quick look: both models, a few solvers, 3 seeds.
#   planopt report scenarios/suites/quick.yaml --out reports/quick
name: quick
title: "planopt quick comparison"
seeds: 3
solvers:
  uav_search: [greedy, greedy1, sweep, random]
  robot_assignment: [hungarian, lp, nearest, priority]
scenarios:
  - scenario: ../uav_search_small.yaml
    overrides: {steps: 40}
  - scenario: ../jobshop.yaml
    overrides: {episodes: 5}
