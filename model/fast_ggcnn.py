"""A trained GG-CNN rewritten into an equivalent, faster inference module (the ``fused`` backend).

Built from the trained weights when a Predictor is made (checkpoints stay as they are); exact up to float
rounding (max |diff| ~2e-7 against eager, ~4e-7 with the Winograd convt3, tests/unit/test_fast_ggcnn.py and
test_winograd.py). The rewrites:

* Transposed convolution as convolution + pixel shuffle (sub-pixel convolution). Per spatial dimension
  ``ConvTranspose(k, s, p)`` computes ``y[o] = sum_{i s + j - p = o} x[i] w[j]``; with ``o = s q + r`` and
  ``c = r + p`` this is ``y[s q + r] = sum_m x[q + c // s - m] w[c % s + s m]`` (``0 <= c % s + s m < k``):
  for each output phase ``r`` an ordinary correlation of ``x`` over offsets ``d = c // s - m``. One
  convolution over all offsets ``dmin..dmax`` (zero taps where a phase has none), on ``x`` padded by
  ``-dmin`` before and ``Q - 1 + dmax - (n - 1)`` after (``Q = ceil(L_out / s)`` rows a phase; ``L_out``
  includes output_padding), gives all s*s phases as channels; shuffling them back gives ``y`` and
  ``s Q - L_out`` extra trailing rows, cropped. ReLU is elementwise, so it is fused into the convolution.
  GG-CNN's convt3 (9x9, stride 3, 16 -> 32 at full resolution, ~80% of the FLOPs) becomes a dense 3x3
  convolution 16 -> 288 at a third of the resolution; convt2 and convt1 likewise.
* The four 2x2 heads as one 32 -> 4 convolution, folded with convt3's shuffle (:class:`PhaseHeads`):
  ``heads(y)[i, j] = sum_{e,f} W_ef y[i + e, j + f]``, so a 1x1 convolution of each phase's 32 channels
  to the 16 products ``W_ef y`` (before shuffling: a phase of a channels-last tensor is a run of 32 floats)
  and the sum of the four shifted products, read straight from the phases by a small C loop
  (model/phase_sum.py, built on first use; without a C compiler, a shuffle of the 16 channels and four
  shifted adds in torch, bit for bit the same). torch's strided copies move 4 floats at a time there:
  ~1.8 ms of the heads' ~4.3 ms on one AVX2 core at 300x300, against ~0.3 ms for the loop.
* convt3's 3x3 convolution (16 -> 288) by Winograd F(4x4, 3x3) in C (model/winograd.py, :class:`Winograd3x3`):
  2.25 multiplies an output instead of 9, with the heads' 1x1 convolution folded into its output transform
  (``fold_heads``), so the 288 channels never go to memory; where that code does not run (no C compiler,
  ``BINGRASP_NATIVE=0``, not fp32 on the CPU, a trace or an export, a CPU without AVX2 + FMA), oneDNN as below.
* oneDNN's fused convolution + ReLU, channels-last throughout (also for the one-channel input), with the
  weights packed once into oneDNN's layout (:class:`FusedConv`) instead of reordered at every call.

Timings: benchmarks/bench_ggcnn.py (benchmarks/RESULTS.md; ``--fused-parts`` times each part switched off).
A batch runs an image at a time. :func:`fuse` returns None for networks it does not know (GG-CNN2): the
Predictor falls back to ``channels_last``. On a GPU, in a trace or an ONNX export, or not in fp32, the same
rewrites run as plain torch ops (no C loop, no packing).
"""

from __future__ import annotations

import copy
import math

import torch
import torch.nn.functional as F
from torch import nn

from . import phase_sum, winograd
from .networks import GGCNN, GGCNNContext, height_context


def _phases_1d(k: int, s: int, p: int):
    """Per phase r: [(offset d, kernel tap j)], and (dmin, dmax) over all phases."""
    phases = []
    for r in range(s):
        c = r + p
        taps = [(c // s - m, c % s + s * m) for m in range(max(0, math.ceil((k - c % s) / s)))]
        phases.append(taps)
    offsets = [d for taps in phases for d, _ in taps]
    return phases, min(offsets), max(offsets)


class FusedConv(nn.Module):
    """``Conv2d`` (+ ``relu``) through oneDNN's fused convolution + ReLU where it runs (fp32 CPU), else plain torch.

    On the oneDNN path the weight goes in pre-packed (``torch.ops.mkldnn._reorder_convolution_weight``, once, at
    the first call, for the layout oneDNN picks on this CPU) instead of being reordered from OIHW at every call."""

    def __init__(self, weight, bias, stride=1, padding=0, relu: bool = True):
        super().__init__()
        self.weight = nn.Parameter(weight.detach().clone(), requires_grad=False)
        self.bias = nn.Parameter(bias.detach().clone(), requires_grad=False)
        self.stride, self.padding, self.relu = _pair(stride), _pair(padding), relu
        self._packed = None

    @classmethod
    def of(cls, conv: nn.Conv2d, relu: bool = True) -> FusedConv:
        if conv.groups != 1 or conv.dilation != (1, 1) or conv.padding_mode != "zeros" or isinstance(conv.padding, str):
            raise ValueError("FusedConv copies plain convolutions only")
        bias = conv.bias if conv.bias is not None else conv.weight.new_zeros(conv.out_channels)
        return cls(conv.weight, bias, conv.stride, conv.padding, relu)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if _onednn(x):
            return torch.ops.mkldnn._convolution_pointwise(
                x, self._packed_weight(x), self.bias, self.padding, self.stride, [1, 1], 1, "relu" if self.relu else "none", [], ""
            )
        x = F.conv2d(x, self.weight, self.bias, self.stride, self.padding)
        return F.relu(x) if self.relu else x

    def _packed_weight(self, x: torch.Tensor) -> torch.Tensor:
        if self._packed is None:
            try:
                w = torch.ops.mkldnn._reorder_convolution_weight(self.weight, self.padding, self.stride, [1, 1], 1, list(x.shape))
            except (RuntimeError, AttributeError):  # a torch without it: the plain weight (reordered per call)
                w = self.weight
            self._packed = w
        return self._packed

    def _apply(self, fn, recurse=True):  # .to(), .float(), .cuda(): the packed copy was of the old weight
        self._packed = None
        return super()._apply(fn, recurse)

    def __getstate__(self):  # deepcopy / pickle: without the packed copy (made again at the next call)
        return {**self.__dict__, "_packed": None}


def _onednn(x: torch.Tensor) -> bool:
    """Does ``x`` take the oneDNN / native path (fp32 on the CPU, not traced or exported)?"""
    return (
        x.device.type == "cpu"
        and x.dtype == torch.float32
        and torch.backends.mkldnn.is_available()
        and not torch.jit.is_tracing()
        and not torch.onnx.is_in_onnx_export()
    )


def _pair(v):
    return list(v) if isinstance(v, (tuple, list)) else [v, v]


class SubPixelConvTranspose(nn.Module):
    """``relu(ConvTranspose2d(x))`` (``relu`` optional) as conv -> relu -> pixel shuffle, exact.

    The convolution's output channels are phase-major (``(r_h * s + r_w) * C_out + c_out``), so the
    shuffle of a channels-last tensor moves whole C_out-float runs. ``crop``: cut the trailing
    rows/columns the phases add beyond the transposed convolution's output (False keeps them:
    ``extra_h``/``extra_w`` at the bottom/right, for a caller that crops later)."""

    def __init__(self, ct: nn.ConvTranspose2d, relu: bool = True, crop: bool = True, use_winograd: bool = False):
        super().__init__()
        (kh, kw), (sh, sw), (ph, pw) = ct.kernel_size, ct.stride, ct.padding
        if sh != sw or ct.groups != 1 or ct.dilation != (1, 1) or ct.padding_mode != "zeros":
            raise ValueError("sub-pixel rewrite needs equal strides, groups 1, dilation 1, zero padding")
        s = self.s = sh
        (oph, opw) = ct.output_padding
        w = ct.weight.detach()  # (C_in, C_out, kh, kw)
        cin, cout = w.shape[:2]
        self.cout = cout
        dims = []
        for k, p, op in ((kh, ph, oph), (kw, pw, opw)):
            phases, dmin, dmax = _phases_1d(k, s, p)
            # L_out = (n - 1) s - 2 p + k + op = s n + t; Q = n + ceil(t / s)
            t = k + op - 2 * p - s
            e = math.ceil(t / s)
            dims.append((phases, dmin, dmax, -dmin, e + dmax, s * e - t))  # ..., pad before, pad after, extra rows
        (phh, dminh, dmaxh, beforeh, afterh, self.extra_h), (phw, dminw, dmaxw, beforew, afterw, self.extra_w) = dims
        weight = w.new_zeros(s * s * cout, cin, dmaxh - dminh + 1, dmaxw - dminw + 1)
        for rh in range(s):
            for rw in range(s):
                rows = slice((rh * s + rw) * cout, (rh * s + rw + 1) * cout)
                for dh, jh in phh[rh]:
                    for dw, jw in phw[rw]:
                        # correlation tap u = d - dmin reads x[q + d]
                        weight[rows, :, dh - dminh, dw - dminw] = w[:, :, jh, jw].t()
        bias = ct.bias.detach() if ct.bias is not None else w.new_zeros(cout)
        pads = (beforeh, afterh, beforew, afterw)
        if min(pads) < 0:
            raise ValueError(f"sub-pixel rewrite: negative padding {pads}")
        if beforeh == afterh and beforew == afterw:  # the convolution pads itself
            padding, self.pad = (beforeh, beforew), None
        else:
            padding, self.pad = (0, 0), (beforew, afterw, beforeh, afterh)  # F.pad order: last dim first
        self.conv = FusedConv(weight, bias.repeat(s * s), 1, padding, relu)
        self.crop = crop
        self.winograd = None  # the C Winograd convolution of the same weights (model/winograd.py), where asked for
        if use_winograd and weight.shape[-2:] == (3, 3):
            self.winograd = Winograd3x3(weight, bias.repeat(s * s), (beforeh, afterh, beforew, afterw), relu)

    def phases(self, x: torch.Tensor) -> torch.Tensor:
        """The (relu'd) output phases, unshuffled: (N, s*s*C_out, Q_h, Q_w), phase-major."""
        if self.winograd is not None:
            y = self.winograd(x)
            if y is not None:
                return y
        if self.pad is not None:
            x = F.pad(x, self.pad)
        return self.conv(x)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = phase_shuffle(self.phases(x), self.s, self.cout)
        if self.crop and (self.extra_h or self.extra_w):
            x = x[..., : x.shape[-2] - self.extra_h, : x.shape[-1] - self.extra_w]
        return x


class Winograd3x3(nn.Module):
    """A 3x3 stride-1 ``conv2d`` (+ ``relu``) of ``F.pad(x, pads)`` by the C Winograd F(4x4, 3x3) code
    (model/winograd.py), weights transformed once here; ``pads`` (top, bottom, left, right). Calling it gives None
    where that code does not run (no C compiler, ``BINGRASP_NATIVE=0``, not fp32 on the CPU, traced or exported,
    with autograd, the check failed, a CPU without AVX2 + FMA where oneDNN is faster): the caller keeps oneDNN."""

    def __init__(self, weight: torch.Tensor, bias: torch.Tensor, pads, relu: bool = True):
        super().__init__()
        u, b = winograd.pack_weight(weight, bias)
        self.register_buffer("u", u, persistent=False)
        self.register_buffer("b", b, persistent=False)
        self.cout, self.pads, self.relu = weight.shape[0], tuple(pads), relu

    def forward(self, x: torch.Tensor, heads=None) -> torch.Tensor | None:
        """The convolution's output (N, C, H, W) channels-last, or with ``heads`` (hw (gc, 16), hb (16,)) the
        16 products of each gc-channel group, every group its own pixel (see :func:`winograd.conv3x3`); or None."""
        fn = winograd.kernel() if _onednn(x) and not (torch.is_grad_enabled() and x.requires_grad) else None
        if fn is None or self.u.dtype != torch.float32 or self.u.device.type != "cpu" or not winograd.avx2():
            return None
        if x.stride(1) != 1:
            x = x.contiguous(memory_format=torch.channels_last)
        ys = [winograd.conv3x3(fn, x[i : i + 1], self.u, self.b, self.cout, self.pads, self.relu, heads=heads) for i in range(x.shape[0])]
        if any(y is None for y in ys):
            return None
        return ys[0] if len(ys) == 1 else torch.cat(ys).contiguous(memory_format=torch.channels_last)


def channels_last(x: torch.Tensor) -> torch.Tensor:
    """``x`` in channels-last strides, also with one channel (where ``contiguous(memory_format=...)`` keeps
    NCHW strides and oneDNN then picks its slower plain layout for the first convolution)."""
    if torch.onnx.is_in_onnx_export():  # layout means nothing to ONNX (and as_strided does not export)
        return x
    if x.shape[1] != 1:
        return x.contiguous(memory_format=torch.channels_last)
    x = x.contiguous()
    n, _, h, w = x.shape
    return x.as_strided(x.shape, (h * w, 1, w, 1))


def phase_shuffle(x: torch.Tensor, s: int, c: int) -> torch.Tensor:
    """(N, s*s*c, H, W), channels phase-major, -> (N, c, s*H, s*W) channels-last: ``PixelShuffle`` for that order."""
    n, _, h, w = x.shape
    y = x.permute(0, 2, 3, 1).reshape(n, h, w, s, s, c).permute(0, 1, 3, 2, 4, 5).reshape(n, s * h, s * w, c)
    return y.permute(0, 3, 1, 2)


class PhaseHeads(nn.Module):
    """``Conv2d(C, H, k)`` (stride 1, no padding) of ``phase_shuffle(z, s, C)``, without shuffling the C channels:
    ``conv(y)[i, j] = sum_{e,f} W[:, :, e, f] y[i + e, j + f]``, so a 1x1 convolution of every phase's C channels
    to the k*k*H products ``P_ef = W[:, :, e, f] y`` (one convolution: the phases of a channels-last ``z`` are
    consecutive runs of C floats), a shuffle of P (k*k*H = 16 channels instead of 32 for GG-CNN), and the sum
    of the k*k shifted products."""

    def __init__(self, weight: torch.Tensor, bias: torch.Tensor, s: int, c: int):
        super().__init__()
        nh, cin, k, k2 = weight.shape
        if cin != c or k != k2:
            raise ValueError("PhaseHeads: square kernel over the shuffled channels")
        self.s, self.c, self.k, self.nh = s, c, k, nh
        wp = weight.detach().permute(2, 3, 0, 1).reshape(k * k * nh, c, 1, 1)  # channel (e * k + f) * H + head
        bp = torch.zeros(k * k * nh, dtype=weight.dtype, device=weight.device)
        bp[:nh] = bias.detach()  # the bias rides on the first tap
        self.conv = FusedConv(wp, bp, relu=False)

    def forward(self, z: torch.Tensor, h: int, w: int, out: torch.Tensor | None = None) -> torch.Tensor:
        """Heads rows 0..h-1, columns 0..w-1 (h + k - 1 <= s * Q_h), (N, H, h, w), into ``out`` when given."""
        n, _, qh, qw = z.shape
        each = z.permute(0, 2, 3, 1).reshape(n, qh, qw * self.s * self.s, self.c).permute(0, 3, 1, 2)  # a phase a pixel
        return self.from_products(self.conv(each), h, w, out)

    def from_products(self, p: torch.Tensor, h: int, w: int, out: torch.Tensor | None = None) -> torch.Tensor:
        """The heads from the products ``p`` (N, k*k*H, Q_h, Q_w * s * s) of the 1x1 convolution, every phase its
        own pixel (channels-last: Q_h, Q_w, s, s, k*k*H floats)."""
        n, qh, qw = p.shape[0], p.shape[2], p.shape[3] // (self.s * self.s)
        s, k, nh = self.s, self.k, self.nh
        fn = phase_sum.kernel() if k == 2 and nh == 4 and s >= 2 and _onednn(p) else None
        if fn is not None:  # the shuffle and the shifted sum in one pass (model/phase_sum.py)
            out = torch.empty(n, nh, h, w, dtype=p.dtype) if out is None else out
            for i in range(n):
                phase_sum.phase_heads_sum(fn, p[i : i + 1], out[i], s)
            return out
        p = p.permute(0, 2, 3, 1).reshape(n, qh, qw, s, s, k * k * nh).permute(0, 1, 3, 2, 4, 5).reshape(n, s * qh, s * qw, k * k * nh)
        terms = [p[:, e : e + h, f : f + w, (e * k + f) * nh : (e * k + f + 1) * nh] for e in range(k) for f in range(k)]
        if out is None and (len(terms) == 1 or torch.jit.is_tracing() or torch.onnx.is_in_onnx_export()):
            return sum(terms[1:], terms[0]).permute(0, 3, 1, 2)
        out = torch.empty(n, nh, h, w, dtype=p.dtype, device=p.device) if out is None else out  # (N, H, h, w) planar
        acc = out.permute(0, 2, 3, 1)
        if len(terms) == 1:
            acc.copy_(terms[0])
            return out
        torch.add(terms[0], terms[1], out=acc)
        for term in terms[2:]:
            acc += term
        return out


class FusedGGCNN(nn.Module):
    """GG-CNN (or GG-CNN with the height-context channel) for inference: same heads, fewer and faster ops."""

    def __init__(self, model: GGCNN, fold_heads: bool = True):
        super().__init__()
        self.context_px = model.context_px if isinstance(model, GGCNNContext) else 0
        self.multiple = model.multiple
        self.conv1, self.conv2, self.conv3 = (FusedConv.of(getattr(model, n)) for n in ("conv1", "conv2", "conv3"))
        self.convt1 = SubPixelConvTranspose(model.convt1)
        self.convt2 = SubPixelConvTranspose(model.convt2)
        self.convt3 = SubPixelConvTranspose(model.convt3, crop=False, use_winograd=True)
        heads = [model.pos_output, model.cos_output, model.sin_output, model.width_output]
        weight = torch.cat([h.weight.detach() for h in heads])
        bias = torch.cat([h.bias.detach() for h in heads])
        self.heads = PhaseHeads(weight, bias, self.convt3.s, self.convt3.cout)
        self.fold_heads = fold_heads  # the heads' 1x1 convolution in convt3's Winograd output transform, where it runs
        # the room head's own network (model/networks.py) in channels-last, a copy: oneDNN's convolutions run it about
        # twice as fast so (300 x 300, 2 threads: 4.0 against 1.9 ms with oneDNN held to AVX2)
        self.room_net = None if model.room_net is None else copy.deepcopy(model.room_net).to(memory_format=torch.channels_last)

    def forward(self, x: torch.Tensor):
        """The four (or, with the room head, five) heads, as GG-CNN returns them."""
        x = self.stacked(x)
        return tuple(x[:, i : i + 1] for i in range(x.shape[1]))

    def stacked(self, x: torch.Tensor) -> torch.Tensor:
        """The heads as one (N, 4 or 5, H, W) tensor. A batch runs an image at a time: each image's activations
        (12 MB at 300x300) stay in cache and in the heap, measured ~20% faster per image than the batch at once."""
        if not (torch.jit.is_tracing() or torch.onnx.is_in_onnx_export()) and x.shape[0] > 1:
            return torch.cat([self._stacked(x[i : i + 1]) for i in range(x.shape[0])])
        return self._stacked(x)

    def _stacked(self, x: torch.Tensor) -> torch.Tensor:
        heads = self._grasp_heads(x)
        if self.room_net is None:
            return heads
        room = self.room_net(x.contiguous(memory_format=torch.channels_last))
        return torch.cat([heads, room.contiguous(memory_format=torch.channels_last)], 1)

    def _grasp_heads(self, x: torch.Tensor) -> torch.Tensor:
        h, w = x.shape[-2:]
        if self.context_px:
            x = torch.cat([x, height_context(x, self.context_px)], dim=1)
        x = channels_last(x)
        x = self.convt2(self.convt1(self.conv3(self.conv2(self.conv1(x)))))
        if self.fold_heads and self.convt3.winograd is not None:
            wh = self.heads.conv.weight  # (16, 32, 1, 1): the heads' 1x1 convolution, folded into convt3
            p = self.convt3.winograd(x, heads=(wh[:, :, 0, 0].t(), self.heads.conv.bias))
            if p is not None:
                return self.heads.from_products(p, h, w)
        return self.heads(self.convt3.phases(x), h, w)


def fuse(model: nn.Module) -> FusedGGCNN | None:
    """The fused inference module of a GG-CNN (or GG-CNN with context), in eval mode on the model's device
    and dtype; None for any other network (the caller falls back)."""
    if type(model) not in (GGCNN, GGCNNContext):
        return None
    p = next(model.parameters())
    with torch.no_grad():
        return FusedGGCNN(model).to(device=p.device, dtype=p.dtype).eval()
