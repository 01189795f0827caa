"""Comparison reports: suites of scenarios x solvers x seeds -> results.csv, report.md/html.

Modules, one job each: ``suite`` (suite YAML -> validated run specs), ``cache`` (run keys and
the per-run files), ``backends`` (local process pool, Ray), ``runner`` (cached or run,
written as each finishes), ``stats`` (means, 95 % CIs, profiles), ``tables``, ``figures``,
``training`` (training-log curves), ``document`` (blocks -> markdown), ``html``, ``cli``.
"""
