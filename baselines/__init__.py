"""Heuristic solvers: the IM-CSPH greedy receding horizon, sweep, random, one-step greedy,
dispatch rules. Registered as planopt solvers through entry points."""
