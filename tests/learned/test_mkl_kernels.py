"""oneMKL's instruction-set kernels on AMD CPUs (learned.mkl_kernels)."""

import json
import os
import subprocess
import sys

import pytest

from learned import mkl_kernels

# A fresh process computes a seeded product with the kernels its environment gives it,
# then prints it and the status.
PRODUCT = """
import json, sys
from learned import require_torch
from learned.mkl_kernels import use_isa_kernels
torch = require_torch("test")
torch.set_num_threads(1)
g = torch.Generator().manual_seed(0)
a, b = torch.randn(512, 512, generator=g), torch.randn(512, 512, generator=g)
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
    # other kernels: float32 sums of 512 terms blocked differently, so equal to rounding
    # and not bit for bit (the same bits would mean the kernels did not change)
    assert isa["product"] != vendor["product"]
    np.testing.assert_allclose(isa["product"], vendor["product"], rtol=1e-4, atol=1e-3)


@pytest.mark.parametrize("setting, expected", [
    ({"env": "keep"}, "vendor default (PLANOPT_MKL_VENDOR=keep)"),
    ({"vendor": "GenuineIntel"}, "vendor default (GenuineIntel CPU)"),
    ({"torch_first": True}, "vendor default (torch was imported first)"),
    ({"library": "missing"}, "not built: scripts/setup.sh builds it"),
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


def test_a_library_without_the_answer_is_not_counted_as_loaded(monkeypatch):
    # any shared library loads; only one whose function says yes switches the kernels
    libm = next((p for p in ("/lib/x86_64-linux-gnu/libm.so.6", "/usr/lib64/libm.so.6")
                 if os.path.isfile(p)), None)
    if libm is None:
        pytest.skip("no libm at the usual paths")
    monkeypatch.setattr(mkl_kernels.platform, "machine", lambda: "x86_64")
    monkeypatch.setattr(mkl_kernels.sys, "platform", "linux")
    monkeypatch.setattr(mkl_kernels, "cpu_vendor", lambda: "AuthenticAMD")
    monkeypatch.setattr(mkl_kernels, "library_path", lambda: mkl_kernels.Path(libm))
    monkeypatch.delenv("PLANOPT_MKL_VENDOR", raising=False)
    monkeypatch.delitem(sys.modules, "torch", raising=False)
    status = mkl_kernels._decide()
    assert status.startswith("vendor default (libm.so.6"), status


def test_an_unknown_setting_is_an_input_error(monkeypatch):
    from planopt.errors import InputError

    monkeypatch.setenv("PLANOPT_MKL_VENDOR", "off")
    with pytest.raises(InputError, match="the one value is 'keep'"):
        mkl_kernels._decide()


def test_resuming_on_other_kernels_warns_and_config_keeps_both(monkeypatch, capsys, tmp_path):
    from learned.train import _warn_if_other_kernels, kernels_of

    keep = "vendor default (PLANOPT_MKL_VENDOR=keep)"
    monkeypatch.setattr(mkl_kernels, "_status", keep)
    _warn_if_other_kernels([keep], tmp_path)
    assert capsys.readouterr().err == ""
    for saved in (["isa (loaded libplanopt_mkl_cpu.so on an AMD CPU)"],
                  ["vendor default (GenuineIntel CPU)"], kernels_of({})):
        _warn_if_other_kernels(saved, tmp_path)
        assert "float rounding" in capsys.readouterr().err
    assert kernels_of({}) == ["unrecorded"] and kernels_of({"mkl_kernels": keep}) == [keep]


def test_a_resumed_run_on_other_kernels_records_both(monkeypatch, tmp_path):
    import json

    pytest.importorskip("torch")
    from learned.train import train
    from planopt.scenario import AssignWorldSpec

    config = tiny_run_config()
    world = AssignWorldSpec(steps=4)
    monkeypatch.setattr(mkl_kernels, "_status", "isa (as if)")
    train(config, world, tmp_path, quiet=True, stop_after=1)
    monkeypatch.setattr(mkl_kernels, "_status", "vendor default (as if)")
    train(config, world, tmp_path, resume=True, quiet=True)
    meta = json.loads((tmp_path / "config.json").read_text())
    assert meta["mkl_kernels"] == ["isa (as if)", "vendor default (as if)"]


def test_config_records_the_machine_and_a_resume_on_another_warns(monkeypatch, tmp_path,
                                                                   capsys):
    import json

    torch = pytest.importorskip("torch")
    from learned import train as training
    from planopt.scenario import AssignWorldSpec

    here = training.machine()
    assert here.endswith(f", {torch.backends.cpu.get_cpu_capability()}, torch"
                         f" {torch.__version__}")
    config = tiny_run_config()
    world = AssignWorldSpec(steps=4)
    training.train(config, world, tmp_path, quiet=True, stop_after=1)
    assert json.loads((tmp_path / "config.json").read_text())["machine"] == [here]
    capsys.readouterr()
    monkeypatch.setattr(training, "machine", lambda: "another CPU, AVX2, torch 9")
    training.train(config, world, tmp_path, resume=True, quiet=True)
    assert "was trained on '" + here + "'" in capsys.readouterr().err
    assert json.loads((tmp_path / "config.json").read_text())["machine"] == [
        here, "another CPU, AVX2, torch 9"]
    meta = json.loads((tmp_path / "config.json").read_text())
    del meta["machine"]  # a run saved before the machine was recorded: nothing to compare
    (tmp_path / "config.json").write_text(json.dumps(meta))
    monkeypatch.setattr(training, "machine", lambda: here)
    training.train(config, world, tmp_path, resume=True, quiet=True)
    assert "was trained on" not in capsys.readouterr().err
    assert json.loads((tmp_path / "config.json").read_text())["machine"] == ["unrecorded", here]


@pytest.mark.parametrize("info, platform_name, expected", [
    ({"model name": "AMD EPYC", "cpu family": "25"}, "", "AMD EPYC (family 25)"),
    ({"model name": "Some CPU"}, "", "Some CPU"),
    ({}, "arm", "arm"),
    ({}, "", "unknown CPU")])
def test_the_machine_names_the_cpu_from_cpuinfo_or_the_platform(monkeypatch, info,
                                                                platform_name, expected):
    torch = pytest.importorskip("torch")
    import platform

    from learned import train as training

    monkeypatch.setattr(mkl_kernels, "cpuinfo", lambda field: info.get(field, ""))
    monkeypatch.setattr(platform, "processor", lambda: platform_name)
    monkeypatch.setattr(platform, "machine", lambda: "")
    assert training.machine() == (f"{expected}, {torch.backends.cpu.get_cpu_capability()},"
                                  f" torch {torch.__version__}")


def test_cpuinfo_reads_the_first_cpus_field(monkeypatch, tmp_path):
    import builtins

    fake = tmp_path / "cpuinfo"
    fake.write_text("processor\t: 0\nvendor_id\t: AuthenticAMD\ncpu family\t: 25\n"
                    "model name\t: AMD EPYC\n\nprocessor\t: 1\nmodel name\t: other\n")
    real_open = builtins.open
    monkeypatch.setattr(builtins, "open", lambda path, *a, **k: real_open(
        fake if path == "/proc/cpuinfo" else path, *a, **k))
    assert (mkl_kernels.cpuinfo("model name"), mkl_kernels.cpuinfo("cpu family"),
            mkl_kernels.cpu_vendor(), mkl_kernels.cpuinfo("absent")) == (
        "AMD EPYC", "25", "AuthenticAMD", "")
    fake.unlink()
    assert mkl_kernels.cpuinfo("model name") == ""


def tiny_run_config():
    """A run of 8 episodes that checkpoints after its first iteration (``stop_after=1``)."""
    from learned.attsched import Config

    return Config(episodes=8, n_envs=4, batch_size=16, buffer_size=200, learning_starts=16,
                  update_every=2, eval_every=4, eval_episodes=2, checkpoint_every=4,
                  actor_units=(8,), critic_units=(8,), encoder_units=4, query_units=4,
                  compile_update=False)
