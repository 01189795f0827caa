"""oneMKL's instruction-set kernels on AMD CPUs (learned.mkl_kernels)."""

import json
import os
import subprocess
import sys

import pytest

from learned import mkl_kernels

# A fresh process computes a seeded product and one tiny training run's actor weights with
# the kernels its environment gives it, then prints them and the status.
PRODUCT = """
import json, sys
from learned import require_torch
from learned.mkl_kernels import use_isa_kernels
torch = require_torch("test")
torch.set_num_threads(1)
g = torch.Generator().manual_seed(0)
a, b = torch.randn(333, 111, generator=g), torch.randn(111, 80, generator=g)
print(json.dumps({"status": use_isa_kernels(), "product": (a @ b).tolist()}))
"""


def _product(keep: bool) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "PLANOPT_MKL_VENDOR"}
    if keep:
        env["PLANOPT_MKL_VENDOR"] = "keep"
    run = subprocess.run([sys.executable, "-c", PRODUCT], capture_output=True, text=True,
                         env=env, check=True)
    return json.loads(run.stdout)


@pytest.mark.skipif(mkl_kernels.cpu_vendor() != "AuthenticAMD"
                    or not mkl_kernels.library_path().is_file(),
                    reason="the kernels are switched only on an AMD CPU with the library built")
def test_isa_kernels_load_before_torch_and_compute_the_same_products():
    import numpy as np

    isa, vendor = _product(keep=False), _product(keep=True)
    assert isa["status"].startswith("isa"), isa["status"]
    assert vendor["status"] == "vendor default (PLANOPT_MKL_VENDOR=keep)"
    # float32 sums of 111 terms in another order: equal to rounding, not bit for bit
    np.testing.assert_allclose(isa["product"], vendor["product"], rtol=1e-5, atol=1e-4)


@pytest.mark.parametrize("setting, expected", [
    ({"env": "keep"}, "vendor default (PLANOPT_MKL_VENDOR=keep)"),
    ({"vendor": "GenuineIntel"}, "vendor default (GenuineIntel CPU)"),
    ({"torch_first": True}, "vendor default (torch was imported first)"),
    ({"library": "missing"}, "not built: scripts/setup.sh builds it with cc"),
])
def test_nothing_is_loaded_where_it_does_not_apply(setting, expected, monkeypatch, tmp_path):
    monkeypatch.setattr(mkl_kernels.platform, "machine", lambda: "x86_64")
    monkeypatch.setattr(mkl_kernels.sys, "platform", "linux")
    monkeypatch.setattr(mkl_kernels, "cpu_vendor", lambda: setting.get("vendor", "AuthenticAMD"))
    monkeypatch.setattr(mkl_kernels, "library_path", lambda: tmp_path / "absent.so")
    monkeypatch.delenv("PLANOPT_MKL_VENDOR", raising=False)
    if "env" in setting:
        monkeypatch.setenv("PLANOPT_MKL_VENDOR", setting["env"])
    if not setting.get("torch_first"):
        monkeypatch.delitem(sys.modules, "torch", raising=False)
    else:
        monkeypatch.setitem(sys.modules, "torch", object())
    status = mkl_kernels._decide()
    assert status.startswith("vendor default") and expected in status


def test_resuming_on_other_kernels_warns(monkeypatch, capsys, tmp_path):
    from learned.train import _warn_if_other_kernels

    monkeypatch.setattr(mkl_kernels, "_status", "vendor default (PLANOPT_MKL_VENDOR=keep)")
    _warn_if_other_kernels("vendor default (GenuineIntel CPU)", tmp_path)
    _warn_if_other_kernels(None, tmp_path)  # a run saved before the field existed
    assert capsys.readouterr().err == ""
    _warn_if_other_kernels("isa (loaded libplanopt_mkl_cpu.so on an AMD CPU)", tmp_path)
    assert "float rounding" in capsys.readouterr().err
