"""Precision and backend chosen from the hardware (model/engine.py): bf16 only where it is native."""

import os
import subprocess
import sys

import pytest

torch = pytest.importorskip("torch")

from bingrasp.model.engine import cpu_description, default_backend, native_bf16, resolve_precision  # noqa: E402

PROBE = (
    "from bingrasp.model.engine import native_bf16, default_backend, resolve_precision; "
    "print(native_bf16('cpu'), default_backend('cpu'), resolve_precision('auto', 'cpu'), resolve_precision('bf16', 'cpu'))"
)


def test_auto_follows_native_bf16():
    native = native_bf16("cpu")
    assert resolve_precision("auto", "cpu") == ("bf16" if native else "fp32")
    assert default_backend("cpu") == ("bf16" if native else "fused")
    assert resolve_precision("fp32", "cpu") == "fp32" and resolve_precision("bf16", "cpu") == "bf16"  # an explicit choice stands
    assert "ISA" in cpu_description() and "cores" in cpu_description()


def test_onednn_avx2_cap_makes_any_cpu_choose_fp32():
    """ONEDNN_MAX_CPU_ISA=AVX2 (a newer CPU behaving like an AVX2-only EPYC) must never pick bf16."""
    env = {**os.environ, "ONEDNN_MAX_CPU_ISA": "AVX2"}
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=120, check=True).stdout.split()
    assert out == ["False", "fused", "fp32", "bf16"]


def test_training_config_default_is_auto():
    from bingrasp.model.config import TrainConfig, load_config

    assert TrainConfig().precision == "auto"
    assert load_config("quick").precision == "auto"
