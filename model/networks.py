"""GG-CNN and GG-CNN2 (Morrison et al. 2018, 2020) in PyTorch, chosen by name.

Both map a depth image (B, 1, H, W) to four raw heads (B, 1, H, W) each: grasp
quality, cos 2a, sin 2a and width / width_scale; built with ``room_head``, a fifth from a
network of its own (:class:`RoomNet`): the hand's room, whether the top-down hand of the
picking benchmark fits there (1) or not (0) (trained on an annotated hand label, model/data.py
``ROOM_LABELS``). GG-CNN needs H and W to be multiples
of 12, GG-CNN2 multiples of 4; :func:`pad_to_multiple` makes any image fit.
The layer sizes reproduce the reference implementation (dougsm/ggcnn): 62,420 and
66,676 parameters.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class GGCNN(nn.Module):
    """The original GG-CNN: three strided convolutions, three transposed ones, four 2x2 heads."""

    multiple = 12

    def __init__(self, input_channels: int = 1, room_head: bool = False):
        super().__init__()
        self.conv1 = nn.Conv2d(input_channels, 32, kernel_size=9, stride=3, padding=3)
        self.conv2 = nn.Conv2d(32, 16, kernel_size=5, stride=2, padding=2)
        self.conv3 = nn.Conv2d(16, 8, kernel_size=3, stride=2, padding=1)
        self.convt1 = nn.ConvTranspose2d(8, 8, kernel_size=3, stride=2, padding=1, output_padding=1)
        self.convt2 = nn.ConvTranspose2d(8, 16, kernel_size=5, stride=2, padding=2, output_padding=1)
        self.convt3 = nn.ConvTranspose2d(16, 32, kernel_size=9, stride=3, padding=3, output_padding=1)
        self.pos_output = nn.Conv2d(32, 1, kernel_size=2)
        self.cos_output = nn.Conv2d(32, 1, kernel_size=2)
        self.sin_output = nn.Conv2d(32, 1, kernel_size=2)
        self.width_output = nn.Conv2d(32, 1, kernel_size=2)
        self.room_net = None
        _init(self)
        if room_head:  # drawn after the other weights, so they are the same with and without it
            self.room_net = RoomNet()

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, ...]:
        depth = x[:, :1]
        x = F.relu(self.conv1(x))
        x = F.relu(self.conv2(x))
        x = F.relu(self.conv3(x))
        x = F.relu(self.convt1(x))
        x = F.relu(self.convt2(x))
        x = F.relu(self.convt3(x))
        return _heads(self, x, depth)


class GGCNN2(nn.Module):
    """GG-CNN2: two pooled stages, two dilated convolutions, bilinear upsampling, 1x1 heads."""

    multiple = 4

    def __init__(self, input_channels: int = 1, room_head: bool = False):
        super().__init__()
        self.features = nn.Sequential(
            nn.Conv2d(input_channels, 16, kernel_size=11, stride=1, padding=5),
            nn.ReLU(inplace=True),
            nn.Conv2d(16, 16, kernel_size=5, stride=1, padding=2),
            nn.ReLU(inplace=True),
            nn.MaxPool2d(kernel_size=2, stride=2),
            nn.Conv2d(16, 16, kernel_size=5, stride=1, padding=2),
            nn.ReLU(inplace=True),
            nn.Conv2d(16, 16, kernel_size=5, stride=1, padding=2),
            nn.ReLU(inplace=True),
            nn.MaxPool2d(kernel_size=2, stride=2),
            nn.Conv2d(16, 32, kernel_size=5, dilation=2, stride=1, padding=4),
            nn.ReLU(inplace=True),
            nn.Conv2d(32, 32, kernel_size=5, dilation=4, stride=1, padding=8),
            nn.ReLU(inplace=True),
            nn.UpsamplingBilinear2d(scale_factor=2),
            nn.Conv2d(32, 16, kernel_size=3, padding=1),
            nn.ReLU(inplace=True),
            nn.UpsamplingBilinear2d(scale_factor=2),
            nn.Conv2d(16, 16, kernel_size=3, padding=1),
            nn.ReLU(inplace=True),
        )
        self.pos_output = nn.Conv2d(16, 1, kernel_size=1)
        self.cos_output = nn.Conv2d(16, 1, kernel_size=1)
        self.sin_output = nn.Conv2d(16, 1, kernel_size=1)
        self.width_output = nn.Conv2d(16, 1, kernel_size=1)
        self.room_net = None
        _init(self)
        if room_head:  # drawn after the other weights, so they are the same with and without it
            self.room_net = RoomNet()

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, ...]:
        return _heads(self, self.features(x), x[:, :1])


def _heads(model: nn.Module, x: torch.Tensor, depth: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """The raw heads of the last features ``x``: quality, cos 2a, sin 2a, width, and where built the room of the
    input ``depth`` (B, 1, H, W) by the room network."""
    heads = model.pos_output(x), model.cos_output(x), model.sin_output(x), model.width_output(x)
    return heads if model.room_net is None else (*heads, model.room_net(depth))


def height_context(x: torch.Tensor, radius_px: int) -> torch.Tensor:
    """How far the highest surface within a (2r+1)-pixel square around each pixel rises above it.

    ``x``: normalised depth (B, 1, H, W), nearer (higher) is lower, as every normalisation here
    has it; the result is in the same units, clipped to [0, 3], from a separable min-pool.
    """
    highest = window_min(window_min(x, radius_px, -1), radius_px, -2)
    return (x - highest).clamp(0, 3)


def window_min(x: torch.Tensor, radius: int, dim: int) -> torch.Tensor:
    """The minimum over ``[i - radius, i + radius]`` along ``dim`` (-1 or -2) of each position (samples beyond the
    border left out), as a min-pool gives it, by windows doubled log2(2r+1) times: :func:`height_context` at r = 60
    on 300 x 300 in 0.46 ms against 79 ms with torch's max_pool2d, which scans the whole window at every pixel."""
    n, k = x.shape[dim], 2 * radius + 1
    m = F.pad(x, (radius, radius) if dim == -1 else (0, 0, radius, radius), value=float("inf"))
    width = 1
    while 2 * width <= k:  # m[i] = min over the padded samples [i, i + width)
        m = torch.minimum(m.narrow(dim, 0, m.shape[dim] - width), m.narrow(dim, width, m.shape[dim] - width))
        width *= 2
    return torch.minimum(m.narrow(dim, 0, n), m.narrow(dim, k - width, n))


class RoomNet(nn.Module):
    """The room head's own network: normalised depth (B, 1, H, W) and its :func:`height_context` to the raw room
    (B, 1, H, W). Three strided convolutions and a dilated one see ~+-64 px, the context channel ~60 px beyond: the
    Panda palm reaches ~115 px from the grasp centre at 0.8 m, GG-CNN's ~66 px receptive field does not. A network
    apart from the grasp network's: a head on GG-CNN's own features learnt nothing beyond the share of grasps with
    room when it read them without training them, and took them from the quality when trained through them (demo
    dataset, seed 0: 2 and 0 of 10 real-depth top-1 grasps on the object, against 10 without it)."""

    context_px = 60

    def __init__(self, channels: int = 16):
        super().__init__()
        self.conv1 = nn.Conv2d(2, channels, kernel_size=9, stride=3, padding=4)
        self.conv2 = nn.Conv2d(channels, channels, kernel_size=5, stride=2, padding=2)
        self.conv3 = nn.Conv2d(channels, channels, kernel_size=3, stride=2, padding=1)
        self.conv4 = nn.Conv2d(channels, channels, kernel_size=5, dilation=2, padding=4)
        self.out = nn.Conv2d(channels, 1, kernel_size=1)
        _init(self)

    def forward(self, depth: torch.Tensor) -> torch.Tensor:
        h, w = depth.shape[-2:]
        x = torch.cat([depth, height_context(depth, self.context_px)], dim=1)
        for conv in (self.conv1, self.conv2, self.conv3, self.conv4):
            x = F.relu(conv(x))
        # the 1x1 output before the (linear) upsampling: the same map, one channel to upsample instead of 16
        return F.interpolate(self.out(x), size=(h, w), mode="bilinear", align_corners=False)


class GGCNNContext(GGCNN):
    """GG-CNN whose first layer also sees :func:`height_context` of its input, a fixed channel:
    the Panda palm (204 mm, ~115 px at 0.8 m with fx 457) reaches well beyond GG-CNN's ~66 px
    receptive field, so on its own a pixel cannot know of the wall or the tall neighbour the palm
    will meet. Same input, heads and export as GG-CNN."""

    context_px = 60

    def __init__(self, input_channels: int = 1, room_head: bool = False):
        super().__init__(input_channels + 1, room_head)

    def forward(self, x: torch.Tensor):
        return super().forward(torch.cat([x, height_context(x, self.context_px)], dim=1))


def _init(model: nn.Module) -> None:
    """Xavier-uniform weights as in the reference code (a seeded torch generator is set by the caller)."""
    for m in model.modules():
        if isinstance(m, (nn.Conv2d, nn.ConvTranspose2d)):
            nn.init.xavier_uniform_(m.weight, gain=1)


NETWORKS = {"ggcnn": GGCNN, "ggcnn2": GGCNN2, "ggcnn_context": GGCNNContext}


def build(name: str, input_channels: int = 1, room_head: bool = False) -> nn.Module:
    """The network called ``name`` (see :data:`NETWORKS`), with the room head where asked."""
    try:
        network = NETWORKS[name]
    except KeyError:
        raise ValueError(f"unknown network {name!r}; choose one of {sorted(NETWORKS)}") from None
    return network(input_channels, room_head)


def count_parameters(model: nn.Module) -> int:
    """Trainable parameter count."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


def pad_to_multiple(x: torch.Tensor, multiple: int) -> tuple[torch.Tensor, tuple[int, int]]:
    """(x padded at the bottom/right by replication to multiples of ``multiple``, original (H, W))."""
    h, w = x.shape[-2:]
    ph, pw = (-h) % multiple, (-w) % multiple
    if ph or pw:
        x = F.pad(x, (0, pw, 0, ph), mode="replicate")
    return x, (h, w)


def compute_loss(outputs, target: torch.Tensor, weight: torch.Tensor | None = None) -> tuple[torch.Tensor, dict[str, float]]:
    """Sum of the four (weighted) mean squared errors, as GG-CNN trains; target (B, 4, H, W).

    With a fifth (room) output the target has six channels: the room (4) and where it is
    known (5, 1 on the pixels a labelled grasp paints); the room's error counts only there."""
    names = ("quality", "cos", "sin", "width", "room")
    weight = torch.ones_like(target[:, :1]) if weight is None else weight
    total, parts = 0.0, {}
    for i, (name, out) in enumerate(zip(names, outputs)):
        w = weight * target[:, 5:6] if i == 4 else weight
        err = (out.float() - target[:, i : i + 1]) ** 2
        loss = (err * w).sum() / w.sum().clamp_min(1.0)
        total = total + loss
        parts[name] = float(loss.detach())
    return total, parts
