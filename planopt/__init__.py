"""planopt: planning for teams of robots and UAVs, exact, relaxed, heuristic and learned."""

__version__ = "0.1.0"
