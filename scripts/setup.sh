#!/usr/bin/env bash
# Set up planopt in ./.venv (idempotent): the CPU build of torch first where this machine
# has it on disk, so that the `torch>=2.3` requirement does not pull a CUDA build of
# several GB, then planopt itself with the learned and test extras.
# --bench also installs what `planopt bench env` and `bench train` compare against (VMAS,
# BenchMARL).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
PIP=(.venv/bin/python -m pip --disable-pip-version-check -q)
if ! .venv/bin/python -c "import torch" 2>/dev/null; then
  # 1) a wheel on this machine's disk (pip's configured find-links), no network;
  # 2) PyTorch's CPU index; 3) whatever PyPI serves.
  "${PIP[@]}" install --no-index torch==2.13.0 2>/dev/null \
    || "${PIP[@]}" install --timeout 20 --retries 1 torch \
         --index-url https://download.pytorch.org/whl/cpu 2>/dev/null \
    || "${PIP[@]}" install "torch>=2.3"
fi
# With the optional Ray backend (planopt[ray], for `planopt report --backend ray` and its
# test); where Ray cannot be installed, without it: that test then skips.
"${PIP[@]}" install -e ".[learned,test,ray]" \
  || { echo "setup.sh: installing without Ray" >&2; "${PIP[@]}" install -e ".[learned,test]"; }
# torch's oneMKL runs generic kernels on AMD CPUs; learned/native/mkl_cpu.c, loaded before
# torch by learned.mkl_kernels, makes it pick them by instruction set (training 1.3x on the
# project's AMD machine). Without a C compiler training runs on the generic kernels.
if command -v cc >/dev/null 2>&1; then
  cc -shared -fPIC -O2 -o .venv/lib/libplanopt_mkl_cpu.so learned/native/mkl_cpu.c \
    || echo "setup.sh: learned/native/mkl_cpu.c not built; training uses oneMKL's generic kernels" >&2
fi
if [ "${1:-}" = "--bench" ]; then
  "${PIP[@]}" install -e ".[learned,test,bench]"
  # BenchMARL without its dependencies: its torchvision requirement (video logging, which the
  # benchmark does not use) would pull a CUDA build of torch; the rest came with [bench].
  "${PIP[@]}" install --no-deps "benchmarl==1.5.2"
fi
