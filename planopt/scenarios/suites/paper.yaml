# The committed comparison (reports/paper/): both papers' problems, every registered solver.
#   planopt report scenarios/suites/paper.yaml --out reports/paper
# Sized to regenerate in under 15 minutes on 2 cores: 5 seeds, 100 steps on the 50x50 map
# (the exact and relaxed solvers take ~0.3 s a window there; the heuristics ~10 ms).
name: paper
title: "planopt: exact, relaxed, heuristic and learned planners on the IM-CSPH and Att-Sched problems"
description: >-
  UAV collaborative search (IM-CSPH) on the README's 50x50 gray area and on a small map
  where the exhaustive oracle `enumerate` can run, and robot-task assignment in the
  Att-Sched job shop (3 robots, 6 machines, 3 needing), a larger shop (10 robots, 15
  tasks, reassigned every 10 steps), the paper's shop with a wall and two pillars (where
  the learned actors trained too), and two shop floors where every task is served in
  sequence along shortest paths: the large shop with aisles, and a floor with a wall and
  pillars (att-sched there with checkpoints trained on each floor, serving in rounds).
  Every solver is scored by the same evaluator.
seeds: 5
solvers:
  uav_search: all
  robot_assignment: all
scenarios:
  - scenario: ../uav_search.yaml
    label: search-50x50
    # the paper's problem: its gray area and its J (the default is calibrated, cue and confirm)
    overrides: {steps: 100, world.map.prior: 0.5, objective.mode: paper,
                objective.w_potential: 5.0, solver.belief: world}
    exclude: [enumerate]          # refuses joint windows of 8 UAVs (3^32 plans)
  - scenario: ../uav_search_small.yaml
    label: search-small
    overrides: {steps: 40}
  - scenario: ../jobshop.yaml
    label: jobshop
    solvers: [hungarian, milp, lp, qp, nearest, priority, routing, att-sched,
              {name: att-sched, label: "att-sched (cost-aware, ours)",
               options: {checkpoint: att-sched-cost.pt}},
              {name: att-sched, label: "att-sched (cost-aware, task reward, ours)",
               options: {checkpoint: att-sched-task.pt}},
              {name: att-sched, label: "att-sched (cost-aware, task reward + service bonus, ours)",
               options: {checkpoint: att-sched-service.pt}},
              {name: att-sched, label: "att-sched (service bonus), controller (ours)",
               options: {checkpoint: att-sched-service.pt, actor: controller}},
              maddpg, size-free]
  - scenario: ../jobshop.yaml
    label: jobshop-direct
    # the same shop and episodes with controller: direct (the default before 2026-12-25),
    # which aims at the machine's centre and is thrown back by its contact, where the
    # default, press, holds each robot pressed on its machine
    overrides: {solver.controller: direct}
    solvers: [hungarian, nearest, priority, size-free,
              {name: att-sched, label: "att-sched (service bonus), controller (ours)",
               options: {checkpoint: att-sched-service.pt, actor: controller}}]
  - scenario: ../jobshop_pillars.yaml
    label: jobshop-pillars
    # the paper's shop with a wall and two pillars; the learned actors trained on this floor
    solvers: [hungarian, milp, lp, qp, nearest, priority, routing,
              {name: att-sched, label: "att-sched (trained on this floor, ours)",
               options: {checkpoint: att-sched-pillars.pt}},
              size-free]
  - scenario: ../jobshop_large.yaml
    label: jobshop-large
    # the committed att-sched and maddpg checkpoints are for 3 robots and 3 tasks; size-free
    # (one scorer for any shop) runs here with the same checkpoint, the cost-aware att-sched
    # with one trained on this shop (10,000 episodes)
    solvers: [hungarian, milp, lp, qp, nearest, priority, routing, size-free,
              {name: att-sched, label: "att-sched (cost-aware, task reward, trained on this shop, ours)",
               options: {checkpoint: att-sched-large.pt}},
              {name: att-sched, label: "att-sched (cost-aware, trained on this shop), controller (ours)",
               options: {checkpoint: att-sched-large.pt, actor: controller}}]
  - scenario: ../jobshop_aisles.yaml
    label: jobshop-aisles
    # every task served in sequence; milp and routing stop at the time limit; att-sched
    # serves in rounds with a checkpoint trained on this floor (10,000 episodes)
    overrides: {solver.time_limit: 0.2}
    solvers: [hungarian, milp, lp, qp, nearest, priority, routing, size-free,
              {name: att-sched, label: "att-sched (trained on this floor, ours)",
               options: {checkpoint: att-sched-aisles.pt}},
              {name: att-sched, label: "att-sched routes, path controller (ours)",
               options: {checkpoint: att-sched-aisles.pt, actor: controller}}]
  - scenario: ../jobshop_obstacles.yaml
    label: jobshop-obstacles
    overrides: {solver.time_limit: 0.2, episodes: 10}
    solvers: [hungarian, milp, lp, qp, nearest, priority, routing, size-free,
              {name: att-sched, label: "att-sched (trained on this floor, ours)",
               options: {checkpoint: att-sched-obstacles.pt}},
              {name: att-sched, label: "att-sched routes, path controller (ours)",
               options: {checkpoint: att-sched-obstacles.pt, actor: controller}}]
training:                         # planopt train's logs (its log.csv), one per seed
  - label: "Att-Sched (paper's loss, argmax decoding)"
    logs: "../../../reports/training/logs/att-sched-seed*.csv"
  - label: "Att-Sched, cost-aware loss + Hungarian decoding (ours)"
    logs: "../../../reports/training/logs/att-sched-cost4-seed*.csv"
    y: eval_return_hungarian      # evaluated with the decoding it trained with
  - label: "Att-Sched, cost-aware + Hungarian, task reward (ours)"
    logs: "../../../reports/training/logs/att-sched-task-seed*.csv"
    y: eval_return_hungarian
  - label: "MADDPG (the paper's baseline)"
    logs: "../../../reports/training/logs/maddpg-seed*.csv"
