"""Learned planners (torch): the attention scheduler on MADDPG, training, checkpoints.

torch is an optional dependency (the extra ``planopt[learned]``); this package imports it
only where a learned solver is built or trained, through ``require_torch``.
"""

EXTRA = "pip install 'planopt[learned]' (./scripts/setup.sh installs it)"


def require_torch(field: str):
    """The torch module, or an InputError naming the extra to install. On an AMD CPU,
    oneMKL is first set to pick its kernels by instruction set (``learned.mkl_kernels``)."""
    from learned.mkl_kernels import use_isa_kernels

    use_isa_kernels()
    try:
        import torch
    except ImportError:
        from planopt.errors import InputError

        raise InputError(f"the learned solvers and `planopt train` need torch: {EXTRA}",
                         field=field) from None
    return torch
