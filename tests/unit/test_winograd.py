"""The C Winograd F(4x4, 3x3) convolution (model/winograd.py) and the ``fused`` backend's convt3 on it.

Known answers against ``torch.nn.functional.conv2d`` (+ relu) on random inputs, on the AVX2 + FMA path and on the
generic one, at 1, 2 and 3 threads (torch's OpenMP team and pthreads), sizes not multiples of 4 and GG-CNN's
channel counts; the heads folded into the
output transform against the 1x1 convolution they replace; the whole fused GG-CNN against eager GG-CNN to 1e-5;
and the fallbacks (``BINGRASP_NATIVE=0``, fp64, autograd) giving the oneDNN path bit for bit. Skips where no C
compiler is found (the oneDNN path is then the only one, tests/unit/test_fast_ggcnn.py).
"""

import pytest

torch = pytest.importorskip("torch")

import torch.nn.functional as F  # noqa: E402

from bingrasp.model import winograd  # noqa: E402
from bingrasp.model.fast_ggcnn import fuse  # noqa: E402
from bingrasp.model.networks import build  # noqa: E402
from tests.unit.test_fast_ggcnn import _trained  # noqa: E402

needs_c = pytest.mark.skipif(winograd.kernel() is None, reason="no C Winograd code (no C compiler, or BINGRASP_NATIVE=0)")
PATHS = [pytest.param(False, id="auto"), pytest.param(True, id="generic")]
TEAMS = [pytest.param(True, id="omp-team"), pytest.param(False, id="pthreads")]


def _case(cin, cout, h, w, seed, scale=1.0):
    g = torch.Generator().manual_seed(seed)
    x = (torch.rand(1, cin, h, w, generator=g) * 2 - 1).contiguous(memory_format=torch.channels_last)
    return x, torch.randn(cout, cin, 3, 3, generator=g) * scale, torch.randn(cout, generator=g) * scale


def _ref(x, weight, bias, pads, relu=True):
    y = F.conv2d(F.pad(x, (pads[2], pads[3], pads[0], pads[1])), weight, bias)
    return F.relu(y) if relu else y


@needs_c
@pytest.mark.parametrize("generic", PATHS)
@pytest.mark.parametrize(
    "cin, cout, h, w, pads",
    [
        (16, 288, 100, 100, (1, 2, 1, 2)),  # GG-CNN's convt3 at 300x300: 101x101 out
        (16, 288, 33, 38, (1, 2, 1, 2)),
        (8, 64, 50, 50, (1, 1, 1, 1)),  # convt2's shape
        (5, 20, 7, 9, (1, 2, 0, 1)),  # channels not multiples of 8 / 16
        (3, 8, 3, 3, (0, 0, 0, 0)),  # one output pixel
        (1, 16, 9, 10, (1, 1, 1, 1)),  # one input channel (its tensor's channel stride is not 1)
        (16, 32, 13, 5, (0, 3, 2, 0)),
    ],
)
@pytest.mark.parametrize("threads", [1, 2, 3])
@pytest.mark.parametrize("team", TEAMS)
def test_winograd_is_conv2d(cin, cout, h, w, pads, threads, generic, team):
    x, weight, bias = _case(cin, cout, h, w, cin + cout + h + w + threads, scale=(cin * 9) ** -0.5)
    u, b = winograd.pack_weight(weight, bias)
    for relu in (True, False):
        kw = dict(relu=relu, threads=threads, generic=generic, block=threads - 1, team=team)  # blocks of 0 (auto), 1, 2 rows
        got = winograd.conv3x3(winograd.kernel(), x, u, b, cout, pads, **kw)
        ref = _ref(x, weight, bias, pads, relu)
        assert got.shape == ref.shape and got.is_contiguous(memory_format=torch.channels_last)
        assert float((got - ref).abs().max()) < 1e-5 * max(1.0, float(ref.abs().max()))


@needs_c
@pytest.mark.parametrize("generic", PATHS)
@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("team", TEAMS)
@pytest.mark.parametrize("cout, gc, h, w", [(288, 32, 100, 100), (64, 32, 11, 14), (48, 16, 6, 9)])
def test_folded_heads_are_the_1x1_convolution_of_each_group(cout, gc, h, w, threads, generic, team):
    x, weight, bias = _case(16, cout, h, w, cout + gc + h, scale=0.1)
    g = torch.Generator().manual_seed(7)
    hw, hb = torch.randn(gc, 16, generator=g) * 0.2, torch.randn(16, generator=g)
    u, b = winograd.pack_weight(weight, bias)
    kw = dict(heads=(hw, hb), threads=threads, generic=generic, team=team)
    got = winograd.conv3x3(winograd.kernel(), x, u, b, cout, (1, 2, 1, 2), **kw)
    ref = winograd._heads_reference(_ref(x, weight, bias, (1, 2, 1, 2)), hw, hb)
    assert got.shape == ref.shape == (1, 16, h + 1, (w + 1) * cout // gc)
    assert float((got - ref).abs().max()) < 1e-5 * max(1.0, float(ref.abs().max()))


@needs_c
def test_misfit_inputs_are_refused():
    x, weight, bias = _case(16, 32, 8, 8, 0)
    u, b = winograd.pack_weight(weight, bias)
    fn = winograd.kernel()
    with pytest.raises(ValueError):
        winograd.conv3x3(fn, x.contiguous(), u, b, 32, (1, 1, 1, 1))  # channels not contiguous
    with pytest.raises(ValueError):
        winograd.conv3x3(fn, x[:, :8], u, b, 32, (1, 1, 1, 1))  # other channel count than the weights
    with pytest.raises(ValueError):
        winograd.conv3x3(fn, x, u, b, 32, (1, 1, 1, 1), heads=(torch.zeros(24, 16), torch.zeros(16)))
    with pytest.raises(ValueError):
        winograd.pack_weight(torch.zeros(4, 4, 5, 5), torch.zeros(4))


def _calls(monkeypatch):
    calls = []
    real = winograd.conv3x3
    monkeypatch.setattr(winograd, "conv3x3", lambda *a, **k: calls.append(k.get("heads") is not None) or real(*a, **k))
    return calls


@needs_c
@pytest.mark.parametrize("name", ["ggcnn", "ggcnn_context"])
@pytest.mark.parametrize("fold", [True, False])
def test_fused_network_on_winograd_gives_the_eager_heads(name, fold, monkeypatch):
    calls = _calls(monkeypatch)
    for model in (_trained(name), _trained(name, 30)):
        x = torch.rand(2, 1, 300, 300) * 2 - 1
        fused = fuse(model)
        fused.fold_heads = fold
        with torch.inference_mode():
            ref, got = torch.cat(model(x), 1), fused.stacked(x)
        assert float((got - ref).abs().max()) < 1e-5
    assert calls == ([fold] * 4 if winograd.avx2() else [])  # one call an image, each with the heads or not


@needs_c
def test_convt3_phases_on_winograd_are_onednn_s(monkeypatch):
    model = _trained("ggcnn")
    fused = fuse(model)
    x = torch.rand(1, 16, 37, 41).contiguous(memory_format=torch.channels_last)
    with torch.inference_mode():
        got = fused.convt3.phases(x)
        fused.convt3.winograd = None
        ref = fused.convt3.phases(x)
    assert got.shape == ref.shape and float((got - ref).abs().max()) < 1e-5


def test_no_winograd_when_switched_off(monkeypatch):
    """BINGRASP_NATIVE=0: no C code, and the fused network is today's oneDNN path bit for bit."""
    model = _trained("ggcnn")
    x = torch.rand(1, 1, 96, 120) * 2 - 1
    oned = fuse(model)
    oned.convt3.winograd = None
    monkeypatch.setenv("BINGRASP_NATIVE", "0")
    winograd.library.cache_clear()
    try:
        assert winograd.kernel() is None and not winograd.avx2()
        with torch.inference_mode():
            assert torch.equal(fuse(model).stacked(x), oned.stacked(x))
    finally:
        monkeypatch.delenv("BINGRASP_NATIVE")
        winograd.library.cache_clear()


@needs_c
def test_other_precisions_and_autograd_take_the_onednn_path(monkeypatch):
    calls = _calls(monkeypatch)
    model = _trained("ggcnn")
    x = torch.rand(1, 1, 48, 48) * 2 - 1
    wino = fuse(model).convt3.winograd
    assert wino(torch.rand(1, 16, 8, 8, requires_grad=True)) is None  # autograd: the torch ops
    assert wino.double()(torch.rand(1, 16, 8, 8, dtype=torch.float64)) is None
    with torch.no_grad():
        wide = fuse(model.double()).stacked(x.double())  # not fp32: plain torch
        assert float((wide - torch.cat(model(x.double()), 1)).abs().max()) < 1e-10
    assert calls == []


def test_weight_transform_is_g_g_gt():
    """Position 6 a + b of the packed weights is (G g G^T)[a, b]; and in 1-D, A^T [(G g) * (B^T d)] is the
    correlation of d with g (the matrices of points 0, 1, -1, 2, -2, inf)."""
    g = torch.tensor(winograd.G, dtype=torch.float64)
    bt = torch.tensor([[4, 0, -5, 0, 1, 0], [0, -4, -4, 1, 1, 0], [0, 4, -4, -1, 1, 0], [0, -2, -1, 2, 1, 0], [0, 2, -1, -2, 1, 0], [0, 4, 0, -5, 0, 1]], dtype=torch.float64)  # fmt: skip
    at = torch.tensor([[1, 1, 1, 1, 1, 0], [0, 1, -1, 2, -2, 0], [0, 1, 1, 4, 4, 0], [0, 1, -1, 8, -8, 1]], dtype=torch.float64)
    d, k = torch.randn(6, dtype=torch.float64), torch.randn(3, dtype=torch.float64)
    assert torch.allclose(at @ ((g @ k) * (bt @ d)), torch.stack([d[i : i + 3] @ k for i in range(4)]))
    kernel = torch.randn(3, 3, dtype=torch.float64)
    u, b = winograd.pack_weight(kernel.reshape(1, 1, 3, 3), torch.ones(1))
    assert u.shape == (1, 36, 8, 16) and b.shape == (16,) and float(b.sum()) == 1.0
    assert torch.allclose(u[0, :, 0, 0].double(), (g @ kernel @ g.T).reshape(36), atol=1e-6)
    assert float(u[0, :, 1:].abs().sum() + u[0, :, :, 1:].abs().sum()) == 0.0  # padding: zeros


def test_a_network_it_does_not_know_is_untouched():
    torch.manual_seed(0)
    assert fuse(build("ggcnn2").eval()) is None
