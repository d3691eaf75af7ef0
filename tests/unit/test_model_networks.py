"""GG-CNN networks, inference backends and checkpoints (model/networks.py, engine.py, checkpoint.py)."""

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from bingrasp.model.checkpoint import load_model, load_state, save_model, save_state  # noqa: E402
from bingrasp.model.engine import Predictor  # noqa: E402
from bingrasp.model.networks import build, compute_loss, count_parameters, height_context, pad_to_multiple, window_min  # noqa: E402


@pytest.fixture(scope="module")
def net():
    torch.manual_seed(0)
    return build("ggcnn").eval()


@pytest.mark.parametrize("name, params", [("ggcnn", 62_420), ("ggcnn2", 66_676), ("ggcnn_context", 62_420 + 32 * 81)])
def test_parameter_counts_and_output_shape(name, params):
    model = build(name)
    assert count_parameters(model) == params
    with torch.no_grad():
        out = model(torch.zeros(2, 1, 300, 300))
    assert len(out) == 4 and all(o.shape == (2, 1, 300, 300) for o in out)


def test_height_context_sees_tall_surfaces_within_its_radius():
    x = torch.zeros(1, 1, 200, 200)
    x[..., 100:111, 100:111] = -1.0  # a block 0.1 m (one unit) higher than the floor around it
    c = height_context(x, 60)
    assert float(c[0, 0, 105, 45]) == pytest.approx(1.0)  # 55 px left of the block: the palm would reach it
    assert float(c[0, 0, 40, 40]) == pytest.approx(1.0)  # diagonally, inside the square
    assert float(c[0, 0, 105, 30]) == 0.0  # 70 px away: out of reach
    assert float(c[0, 0, 105, 105]) == 0.0  # on the block: nothing is higher
    x[..., 0, 0] = -9.0
    assert float(height_context(x, 60)[0, 0, 5, 5]) == 3.0  # clipped


@pytest.mark.parametrize("shape, radius", [((1, 1, 37, 53), 1), ((2, 1, 40, 30), 7), ((1, 1, 50, 20), 16)])
def test_window_min_is_the_minimum_over_the_window_inside_the_image(shape, radius):
    x = torch.randn(shape, generator=torch.Generator().manual_seed(1))
    for dim in (-1, -2):
        n = shape[dim]
        expected = torch.stack(
            [x.narrow(dim, max(i - radius, 0), min(i + radius, n - 1) - max(i - radius, 0) + 1).amin(dim) for i in range(n)], dim
        )
        assert torch.equal(window_min(x, radius, dim), expected)


def test_context_network_feeds_the_context_to_its_first_layer():
    torch.manual_seed(0)
    model = build("ggcnn_context").eval()
    x = torch.zeros(1, 1, 300, 300)
    x[..., 150:160, 200:210] = -1.0
    seen = {}
    model.conv1.register_forward_hook(lambda module, inputs, output: seen.update(x=inputs[0]))
    with torch.no_grad():
        heads = model(x)
    assert seen["x"].shape == (1, 2, 300, 300) and len(heads) == 4 and heads[0].shape == (1, 1, 300, 300)
    assert torch.equal(seen["x"][:, :1], x) and torch.equal(seen["x"][:, 1:], height_context(x, model.context_px))


def test_unknown_network_is_named():
    with pytest.raises(ValueError, match="ggcnn2"):
        build("resnet")


def test_padding_makes_any_size_fit():
    x = torch.arange(7 * 10, dtype=torch.float32).reshape(1, 1, 7, 10)
    y, hw = pad_to_multiple(x, 12)
    assert y.shape == (1, 1, 12, 12) and hw == (7, 10)
    assert torch.equal(y[..., :7, :10], x) and torch.equal(y[..., 11, :10], x[..., 6, :])


def _inputs():
    rng = np.random.default_rng(0)
    return rng.uniform(-1, 1, (1, 1, 300, 300)).astype(np.float32), rng.uniform(-1, 1, (150, 200)).astype(np.float32)


@pytest.mark.parametrize("backend", ["channels_last", "torchscript", "onnx"])
def test_fp32_backends_match_eager(net, backend):
    if backend == "onnx":
        pytest.importorskip("onnx")
        pytest.importorskip("onnxruntime")
    eager = Predictor(net, backend="eager")
    fast = Predictor(net, backend=backend)
    for x in _inputs():
        ref = eager(x)
        got = fast(x)
        assert got.shape == ref.shape == (1, 4, *x.shape[-2:])
        assert np.abs(got - ref).max() < 1e-4


@pytest.mark.parametrize("backend", ["torchscript", "onnx"])
def test_context_network_exports(backend):
    if backend == "onnx":
        pytest.importorskip("onnx")
        pytest.importorskip("onnxruntime")
    torch.manual_seed(0)
    model = build("ggcnn_context").eval()
    x = _inputs()[1]
    assert np.abs(Predictor(model, backend=backend)(x) - Predictor(model, backend="eager")(x)).max() < 1e-4


def test_bf16_backend_is_close_and_leaves_the_network_alone(net):
    x = _inputs()[0]
    ref = Predictor(net, backend="eager")(x)
    got = Predictor(net, backend="bf16")(x)
    assert np.abs(got - ref).max() < 0.05 * max(np.abs(ref).max(), 1e-3)
    assert all(p.dtype == torch.float32 for p in net.parameters())  # the caller's network is not converted
    np.testing.assert_array_equal(Predictor(net, backend="eager")(x), ref)


def test_weighted_loss_ignores_zero_weight():
    out = [torch.zeros(1, 1, 4, 4) for _ in range(4)]
    target = torch.zeros(1, 4, 4, 4)
    target[:, :, 0, 0] = 5.0
    w = torch.ones(1, 1, 4, 4)
    w[..., 0, 0] = 0
    loss, parts = compute_loss(out, target, w)
    assert float(loss) == 0.0
    loss, parts = compute_loss(out, target)
    assert float(loss) == pytest.approx(4 * 25 / 16) and parts["quality"] == pytest.approx(25 / 16)


def test_model_round_trip_with_weights_only(tmp_path, net):
    save_model(tmp_path, net, {"network": "ggcnn", "normalisation": {"mode": "minmax"}, "width_scale_px": 150.0})
    model, meta = load_model(tmp_path)
    assert meta["network"] == "ggcnn" and json.loads((tmp_path / "model.json").read_text())["format"] == "bingrasp.ggcnn_model"
    for a, b in zip(model.state_dict().values(), net.state_dict().values()):
        assert torch.equal(a, b)
    save_state(tmp_path / "s.pt", {"epoch": 3, "model": net.state_dict()})
    assert load_state(tmp_path / "s.pt")["epoch"] == 3
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="bad.pt"):
        load_state(tmp_path / "bad.pt")
    with pytest.raises(FileNotFoundError, match="nowhere"):
        load_model(tmp_path / "nowhere")


def test_ggcnn2_runs_on_any_image_size():
    torch.manual_seed(1)
    model = build("ggcnn2")
    x = np.random.default_rng(3).uniform(-1, 1, (143, 201)).astype(np.float32)
    ref = Predictor(model, backend="eager")(x)
    assert ref.shape == (1, 4, 143, 201)
    assert np.abs(Predictor(model, backend="channels_last")(x) - ref).max() < 1e-4


class _Probe(torch.nn.Module):
    """Heads that show what the network saw: quality = its input, width = 1 network pixel."""

    def forward(self, x):
        ones = torch.ones_like(x)
        return x, ones, 0 * x, ones


def test_input_scale_runs_the_network_on_a_smaller_image_and_returns_image_sized_heads():
    seen = []
    probe = _Probe()
    probe.register_forward_hook(lambda module, args, out: seen.append(tuple(args[0].shape[-2:])))
    x = np.zeros((60, 80), np.float32)
    x[:, 40:] = 1.0  # a step edge at column 40
    heads = Predictor(probe, backend="eager", input_scale=0.5)(x)
    assert seen == [(30, 40)] and heads.shape == (1, 4, 60, 80)
    np.testing.assert_allclose(heads[0, 3], 2.0)  # 1 network pixel is 2 image pixels
    np.testing.assert_allclose(heads[0, 0, :, :38], 0.0, atol=1e-6)
    np.testing.assert_allclose(heads[0, 0, :, 42:], 1.0, atol=1e-6)  # the edge comes back where it was
    same = Predictor(probe, backend="eager")(x)
    np.testing.assert_allclose(same[0, 0], x) and np.testing.assert_allclose(same[0, 3], 1.0)
    with pytest.raises(ValueError, match="input_scale"):
        Predictor(probe, backend="eager", input_scale=1.5)
