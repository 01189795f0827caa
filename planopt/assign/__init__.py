"""Model B: robot-task assignment in a job shop (docs/design.md §4).

``env`` (batched MPE-style environment), ``pz`` (PettingZoo wrapper), ``instances``
(per-episode draws), ``costs`` (the one evaluator), ``problem`` (the frozen decision data),
``exact`` / ``relaxed`` (solvers), ``controller`` (go-to-goal and press), ``episode`` (the
CLI run).
"""
