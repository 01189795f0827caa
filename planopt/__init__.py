"""planopt: planning for teams of robots and UAVs, exact, relaxed, heuristic and learned.

    import planopt
    result = planopt.solve("scenarios/uav_search_small.yaml", seed=1)
    print(result.summary())

``load``, ``solve``, ``plot`` and ``Result`` come from ``planopt.api`` and are imported on
first use, so ``planopt --help`` stays fast.
"""

__version__ = "0.1.0"
__all__ = ["InputError", "Result", "animate", "estimate", "load", "plot", "solve",
           "__version__"]

_PUBLIC = {"load": "planopt.api", "solve": "planopt.api", "plot": "planopt.api",
           "animate": "planopt.api", "estimate": "planopt.api",
           "Result": "planopt.results", "InputError": "planopt.errors"}


def __getattr__(name: str):
    if name in _PUBLIC:
        import importlib

        return getattr(importlib.import_module(_PUBLIC[name]), name)
    raise AttributeError(f"module 'planopt' has no attribute {name!r}")


def __dir__() -> list[str]:
    # the lazily imported names too, for tab completion and help()
    return sorted(set(globals()) | set(_PUBLIC))
