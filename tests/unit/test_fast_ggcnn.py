"""The ``fused`` inference backend (model/fast_ggcnn.py): the same heads as eager GG-CNN, to float tolerance.

Known answers only (no timing). oneDNN picks its kernels by ISA: :func:`test_equivalence_under_avx2_cap`
runs the equivalence again in a subprocess with ``ONEDNN_MAX_CPU_ISA=AVX2`` (on an AVX-512/AMX CPU that is
the other code path; on an AVX2-only CPU the same one), on one thread and on two. The C heads
sum (model/phase_sum.py) is checked bit for bit against the torch formula, and the network with it against
the network without it; where no C compiler is found those tests skip and the torch path is what runs. To try any other cap by hand:
``ONEDNN_MAX_CPU_ISA=SSE41 .venv/bin/python -m pytest -q tests/unit/test_fast_ggcnn.py``.
"""

import os
import subprocess
import sys

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from torch import nn  # noqa: E402

from bingrasp.model import phase_sum  # noqa: E402
from bingrasp.model.engine import Predictor  # noqa: E402
from bingrasp.model.fast_ggcnn import FusedGGCNN, SubPixelConvTranspose, fuse  # noqa: E402
from bingrasp.model.networks import GGCNN, GGCNNContext, build, compute_loss  # noqa: E402

TOL = 1e-4


def _max_diff(a, b) -> float:
    return max(float((x - y).abs().max()) for x, y in zip(a, b))


def _trained(name: str, steps: int = 3) -> nn.Module:
    """A network a few Adam steps away from its initialisation (weights and biases no longer as built)."""
    torch.manual_seed(1)
    model = build(name)
    opt = torch.optim.Adam(model.parameters(), 1e-2)
    x, y = torch.rand(2, 1, 48, 48) * 2 - 1, torch.rand(2, 4, 48, 48)
    for _ in range(steps):
        loss, _ = compute_loss(model(x), y)
        opt.zero_grad()
        loss.backward()
        opt.step()
    return model.eval()


@pytest.fixture(scope="module", params=["ggcnn", "ggcnn_context"])
def nets(request):
    torch.manual_seed(0)
    return {"random": build(request.param).eval(), "trained": _trained(request.param)}


@pytest.mark.parametrize(
    "k, s, p, op",
    [(3, 2, 1, 1), (5, 2, 2, 1), (9, 3, 3, 1), (9, 3, 3, 0), (4, 2, 1, 0), (3, 1, 1, 0), (2, 2, 0, 0), (5, 3, 0, 2), (7, 2, 3, 1)],
)
def test_subpixel_convolution_is_the_transposed_convolution(k, s, p, op):
    """GG-CNN's three (convt1, convt2, convt3) and others: odd and even kernels, output_padding, no padding."""
    torch.manual_seed(k * 100 + s * 10 + p + op)
    ct = nn.ConvTranspose2d(3, 5, k, s, p, op)
    for relu in (False, True):
        sub = SubPixelConvTranspose(ct, relu=relu)
        for hw in ((6, 6), (5, 8)):
            x = torch.randn(2, 3, *hw)
            with torch.no_grad():
                ref = ct(x)
                ref = torch.relu(ref) if relu else ref
                got = sub(x)
            assert got.shape == ref.shape
            assert float((got - ref).abs().max()) < 1e-5


@pytest.mark.parametrize("hw", [(144, 144), (300, 300), (96, 120)])
@pytest.mark.parametrize("batch", [1, 3])
def test_fused_network_gives_the_eager_heads(nets, hw, batch):
    x = torch.rand(batch, 1, *hw) * 2 - 1
    for kind, model in nets.items():
        fused = fuse(model)
        assert isinstance(fused, FusedGGCNN) and (fused.context_px > 0) == isinstance(model, GGCNNContext)
        with torch.inference_mode():
            ref, got = model(x), fused(x)
        assert [tuple(o.shape) for o in got] == [tuple(o.shape) for o in ref] == [(batch, 1, *hw)] * 4
        assert _max_diff(got, ref) < TOL, kind


def test_fused_module_leaves_the_network_alone(nets):
    model = nets["trained"]
    before = {k: v.clone() for k, v in model.state_dict().items()}
    fuse(model)
    assert all(torch.equal(before[k], v) for k, v in model.state_dict().items())


@pytest.mark.parametrize("input_scale", [1.0, 0.5])
def test_predictor_fused_backend(nets, input_scale):
    """Through Predictor's call path: numpy in, padding to multiples of 12, batches, input_scale < 1."""
    rng = np.random.default_rng(0)
    for model in nets.values():
        eager = Predictor(model, backend="eager", input_scale=input_scale)
        fused = Predictor(model, backend="fused", input_scale=input_scale)
        assert fused.backend == "fused"
        for x in (rng.uniform(-1, 1, (290, 301)), rng.uniform(-1, 1, (3, 150, 200)), rng.uniform(-1, 1, (2, 1, 300, 300))):
            x = x.astype(np.float32)
            ref, got = eager(x), fused(x)
            assert got.dtype == np.float32 and got.shape == ref.shape
            assert np.abs(got - ref).max() < TOL


def test_other_networks_fall_back_to_channels_last():
    torch.manual_seed(0)
    model = build("ggcnn2").eval()
    assert fuse(model) is None
    p = Predictor(model, backend="fused")
    assert p.backend == "channels_last"
    x = np.random.default_rng(1).uniform(-1, 1, (1, 1, 96, 96)).astype(np.float32)
    assert np.abs(p(x) - Predictor(model, backend="eager")(x)).max() < TOL


@pytest.mark.filterwarnings("ignore::torch.jit.TracerWarning", "ignore::FutureWarning")
def test_traced_fused_network_gives_the_eager_heads():
    """The trace (torch.jit, and so the ONNX exporter) takes the plain-torch path of the same rewrite."""
    model = _trained("ggcnn")
    x = torch.rand(2, 1, 96, 120) * 2 - 1
    with torch.inference_mode():
        ref = model(x)
    with torch.no_grad():
        traced = torch.jit.trace(fuse(model), x[:1])
        got = traced(x)
    assert _max_diff(got, ref) < TOL


PROBE = """
import sys
import torch
from bingrasp.model.fast_ggcnn import fuse
from bingrasp.model.networks import build
torch.set_num_threads(int(sys.argv[1]))
worst = 0.0
for name in ("ggcnn", "ggcnn_context"):
    torch.manual_seed(0)
    model = build(name).eval()
    x = torch.rand(3, 1, 96, 120) * 2 - 1
    with torch.inference_mode():
        worst = max(worst, max(float((a - b).abs().max()) for a, b in zip(model(x), fuse(model)(x))))
        worst = max(worst, max(float((a - b).abs().max()) for a, b in zip(model(x[:1]), fuse(model)(x[:1]))))  # a batch of one
print(worst)
"""


@pytest.mark.parametrize("threads", [1, 2])
def test_equivalence_under_avx2_cap(threads):
    """On one and on two intra-op threads, with the C sum where it builds."""
    env = {**os.environ, "ONEDNN_MAX_CPU_ISA": "AVX2", "OMP_NUM_THREADS": str(threads)}
    cmd = [sys.executable, "-c", PROBE, str(threads)]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300, check=True).stdout
    assert float(out.split()[-1]) < TOL


def test_fused_is_exact_only_for_the_classes_it_knows():
    class Wider(GGCNN):
        pass

    assert fuse(Wider().eval()) is None  # a subclass may change forward: not rewritten


needs_native = pytest.mark.skipif(
    phase_sum.kernel() is None, reason="no C heads sum (no C compiler, or BINGRASP_NATIVE=0): the torch path is the only one"
)


@needs_native
@pytest.mark.parametrize("s, h, w, i0", [(3, 300, 300, 0), (3, 96, 120, 0), (3, 48, 60, 21), (2, 10, 14, 3), (5, 20, 9, 4)])
def test_native_sum_is_the_torch_formula_bit_for_bit(s, h, w, i0):
    """Rows from i0 into a view of a larger output (row and plane strides not the view's own)."""
    torch.manual_seed(s + h + w + i0)
    qh, qw = (i0 + h) // s + 1, w // s + 1
    p = torch.randn(1, 16, qh, qw * s * s).contiguous(memory_format=torch.channels_last)
    big = torch.full((4, h + 5, w + 3), float("nan"))
    phase_sum.phase_heads_sum(phase_sum.kernel(), p, big[:, 2 : 2 + h, 1 : 1 + w], s, i0)
    ref = phase_sum._reference(p[0].permute(1, 2, 0), s, i0 + h, w)[:, i0:]
    assert torch.equal(big[:, 2 : 2 + h, 1 : 1 + w], ref)
    assert big[:, :2].isnan().all() and big[:, 2 + h :].isnan().all() and big[:, :, 0].isnan().all() and big[:, :, 1 + w :].isnan().all()
    with pytest.raises(ValueError):  # rows beyond the products
        phase_sum.phase_heads_sum(phase_sum.kernel(), p, torch.empty(4, s * qh, w), s)


@needs_native
def test_fused_heads_with_and_without_the_c_sum_are_the_same_bits(nets, monkeypatch):
    x = torch.rand(1, 1, 144, 168) * 2 - 1
    fused = fuse(nets["trained"])
    with torch.inference_mode():
        native = fused.stacked(x)
        monkeypatch.setattr(phase_sum, "kernel", lambda: None)
        torch_path = fused.stacked(x)
    assert torch.equal(native, torch_path)


def test_no_c_sum_when_switched_off(monkeypatch):
    monkeypatch.setenv("BINGRASP_NATIVE", "0")
    phase_sum.kernel.cache_clear()
    try:
        assert phase_sum.kernel() is None
    finally:
        monkeypatch.delenv("BINGRASP_NATIVE")
        phase_sum.kernel.cache_clear()


def test_fused_module_copies_after_use(nets):
    """The packed oneDNN weights are not copied (made again at the next call); deepcopy and .to() work after use."""
    import copy

    fused = fuse(nets["trained"])
    x = torch.rand(1, 1, 48, 48) * 2 - 1
    with torch.inference_mode():
        ref = fused.stacked(x)
        twin = copy.deepcopy(fused)
        assert torch.equal(twin.stacked(x), ref)
        wide = copy.deepcopy(fused).to(torch.float64)  # not fp32: the plain torch path
        assert float((wide.stacked(x.double()) - ref.double()).abs().max()) < TOL
