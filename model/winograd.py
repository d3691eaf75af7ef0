"""A 3x3 stride-1 convolution (+ bias + ReLU) by Winograd's F(4x4, 3x3), in C: the ``fused`` backend's convt3.

GG-CNN's convt3 as a sub-pixel convolution (model/fast_ggcnn.py) is a dense 3x3 convolution 16 -> 288 channels over
~101 x 101 pixels, ~80 % of the network's multiply-adds; oneDNN's direct convolution already runs it near the FMA
peak. F(4x4, 3x3) computes each 4x4 output tile from a 6x6 input tile with 36 multiplies a channel pair instead of
144: the input tile's transform ``V = B^T d B``, for each of the 36 positions a small GEMM ``M = V U`` over the
input channels ([tiles x cin] x [cin x cout]), and ``Y = A^T M A``. Points 0, 1, -1, 2, -2 and infinity (Lavin &
Gray's matrices); with fp32 accumulation the heads stay within ~1e-6 of eager GG-CNN
(tests/unit/test_winograd.py). The weights ``U = G g G^T`` are transformed once, in float64, when the module is
built (:func:`pack_weight`).

The C code (model/winograd_c.py, built by model/native.py) has an AVX2 + FMA path (function attributes, picked at
run time with ``__builtin_cpu_supports``) and a generic one for any other CPU; blocks of tile rows are shared by
``torch.get_num_threads()`` threads: torch's own OpenMP team (the runtime torch loaded, reached through its
``GOMP_parallel``; no OpenMP linked here), else pthreads. Work is blocked: a few tile rows' transformed
input (~120 KB at cin 16) stays in L2, a 6-tile x 16-channel slab of the 36 products in L1 (a 6 x 16 register-blocked
micro-kernel). With ``heads`` the 1x1 convolution after the ReLU (GG-CNN's four 2x2 heads per phase, 32 -> 16) runs
on each 6-tile slab while it is in L1, and only its products are stored (streaming stores, past the caches).
:func:`kernel` returns None (the caller keeps oneDNN) without a compiler, with ``BINGRASP_NATIVE=0`` or when the
once-per-process check against ``torch.nn.functional.conv2d`` fails.
"""

from __future__ import annotations

import ctypes
import functools

import torch
import torch.nn.functional as F

from . import native, winograd_c

# G of F(4, 3), points 0, 1, -1, 2, -2, inf: U = G g G^T (6x6 per 3x3 kernel)
G = ((1 / 4, 0, 0), (-1 / 6, -1 / 6, -1 / 6), (-1 / 6, 1 / 6, -1 / 6), (1 / 24, 1 / 12, 1 / 6), (1 / 24, -1 / 12, 1 / 6), (0, 0, 1))
BLOCK_TILES = 48  # tiles a block (whole tile rows): their transformed input, 36 x tiles x cin floats, stays in L2


def pack_weight(weight: torch.Tensor, bias: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(cout, cin, 3, 3), (cout,) -> the transformed weights, float32 ``(cout_p / 16, 36, cin_p, 16)`` (cin_p: cin
    rounded up to 8, cout_p: cout to 16, zero padded; position ``6 a + b`` of ``G g G^T``), and the bias padded to cout_p."""
    cout, cin, k, k2 = weight.shape
    if (k, k2) != (3, 3):
        raise ValueError("Winograd F(4x4, 3x3): a 3x3 kernel")
    g = torch.tensor(G, dtype=torch.float64)
    u = torch.einsum("ai,ocij,bj->ocab", g, weight.detach().cpu().double(), g)  # (cout, cin, 6, 6)
    cinp, coutp = -(-cin // 8) * 8, -(-cout // 16) * 16
    packed = torch.zeros(coutp, cinp, 36, dtype=torch.float64)
    packed[:cout, :cin] = u.reshape(cout, cin, 36)
    packed = packed.reshape(coutp // 16, 16, cinp, 36).permute(0, 3, 2, 1).contiguous()
    b = torch.zeros(coutp, dtype=torch.float64)
    b[:cout] = bias.detach().cpu().double()
    return packed.float(), b.float()


@functools.lru_cache(maxsize=1)
def library() -> ctypes.CDLL | None:
    """The built library, checked once per process against ``F.conv2d`` on both code paths; None where there is none."""
    lib = native.load("winograd", winograd_c.source(), ("-pthread",))
    if lib is None or not hasattr(lib, "bingrasp_winograd_conv3x3"):
        return None
    fn = lib.bingrasp_winograd_conv3x3
    ptr, i, long_ = ctypes.c_void_p, ctypes.c_int, ctypes.c_long
    fn.argtypes = [ptr, long_, long_, i, i, i, ptr, ptr, i, ptr, long_, long_] + [i] * 5 + [ptr, ptr] + [i] * 4 + [ptr]
    fn.restype = ctypes.c_int
    lib.bingrasp_winograd_avx2.restype = ctypes.c_int
    g = torch.Generator().manual_seed(0)
    for cin, cout, h, w, pads in ((5, 20, 7, 9, (1, 2, 0, 1)), (16, 64, 10, 6, (1, 1, 1, 1))):
        x = torch.randn(1, cin, h, w, generator=g).contiguous(memory_format=torch.channels_last)
        wt, b = torch.randn(cout, cin, 3, 3, generator=g), torch.randn(cout, generator=g)
        ref = F.relu(F.conv2d(F.pad(x, (pads[2], pads[3], pads[0], pads[1])), wt, b))
        u, bp = pack_weight(wt, b)
        hw, hb = torch.randn(32, 16, generator=g), torch.randn(16, generator=g)  # heads of 32-channel groups
        ref_heads = _heads_reference(ref, hw, hb) if cout % 32 == 0 else None
        for generic, team in ((False, True), (False, False), (True, True)):
            for threads in (1, 2):
                got = conv3x3(fn, x, u, bp, cout, pads, threads=threads, generic=generic, team=team)
                if got is None or not torch.allclose(got, ref, rtol=1e-4, atol=1e-4):
                    return None
                if ref_heads is not None:
                    heads = conv3x3(fn, x, u, bp, cout, pads, threads=threads, generic=generic, heads=(hw, hb), team=team)
                    if heads is None or not torch.allclose(heads, ref_heads, rtol=1e-4, atol=1e-4):
                        return None
    return lib


def _heads_reference(y: torch.Tensor, hw: torch.Tensor, hb: torch.Tensor) -> torch.Tensor:
    """What :func:`conv3x3` with ``heads`` gives, from its output without: (1, C, H, W) -> (1, 16, H, W * C / gc)."""
    n, c, h, w = y.shape
    gc = hw.shape[0]
    groups = y.permute(0, 2, 3, 1).reshape(n, h, w * (c // gc), gc)  # every group of gc channels its own pixel
    return (groups @ hw + hb).permute(0, 3, 1, 2)


def kernel():
    """The checked convolution (a ctypes function, see :func:`conv3x3`), or None where there is none."""
    lib = library()
    return None if lib is None else lib.bingrasp_winograd_conv3x3


@functools.lru_cache(maxsize=1)
def omp_team() -> int | None:
    """The address of ``GOMP_parallel`` of the OpenMP runtime torch already runs its threads on (libgomp, or
    another runtime with that entry), or None (ATen on another thread pool, or the symbol not in the process)."""
    if "ATen parallel backend: OpenMP" not in torch.__config__.parallel_info():
        return None
    try:
        return ctypes.cast(ctypes.CDLL(None).GOMP_parallel, ctypes.c_void_p).value
    except (AttributeError, OSError):
        return None


def avx2() -> bool:
    """Does this CPU take the C code's AVX2 + FMA path (False: the generic one, or no C code)?"""
    lib = library()
    return lib is not None and bool(lib.bingrasp_winograd_avx2())


def conv3x3(fn, x, u, bias, cout: int, pads, relu=True, heads=None, threads=None, generic=False, block=0, team=True):
    """``relu(conv2d(F.pad(x, pads), weight) + bias)`` of one image, ``x`` (1, cin, h, w) float32 with contiguous
    channels (channels-last), ``pads`` (top, bottom, left, right) >= 0; ``u``, ``bias`` from :func:`pack_weight`.
    Returns (1, cout, oh, ow) channels-last, ``oh = h + top + bottom - 2``; None when the C code reports a failure.
    ``heads`` (hw (gc, 16), hb (16,)): instead, for each group of gc consecutive output channels (gc a multiple of
    16 dividing cout) its 16 products ``hw^T y + hb``, every group its own pixel: (1, 16, oh, ow * cout / gc)
    channels-last, so (oh, ow, cout / gc, 16) in memory; the convolution's output never goes to memory.
    ``threads``: default ``torch.get_num_threads()``; ``generic``: the plain-C path even on an AVX2 CPU;
    ``block``: tile rows a block (0: about :data:`BLOCK_TILES` tiles); ``team``: run on torch's OpenMP threads
    where :func:`omp_team` finds them (False: pthreads of its own, which share the cores with torch's threads
    while these spin after a parallel region: measured ~2x slower at 2 threads right after a oneDNN layer)."""
    n, cin, h, w = x.shape
    top, bottom, left, right = pads
    oh, ow = h + top + bottom - 2, w + left + right - 2
    ok = n == 1 and x.dtype == u.dtype == bias.dtype == torch.float32 and (x.stride(1) == 1 or cin == 1) and min(pads) >= 0
    if not (ok and u.is_contiguous() and u.shape[1:] == (36, -(-cin // 8) * 8, 16) and u.shape[0] * 16 >= cout and oh > 0 and ow > 0):
        raise ValueError(f"conv3x3: input {tuple(x.shape)}, weights {tuple(u.shape)}, pads {pads} do not fit")
    hw, hb, gc = None, None, 0
    if heads is not None:
        hw, hb = (t.detach().float().contiguous() for t in heads)
        gc = hw.shape[0]
        if hw.shape != (gc, 16) or hb.shape != (16,) or gc % 16 or cout % gc:
            raise ValueError(f"conv3x3: heads {tuple(hw.shape)}, {tuple(hb.shape)} for {cout} channels do not fit")
    y = torch.empty(1, oh, ow * (cout // gc if gc else 1), 16 if gc else cout, dtype=torch.float32)
    threads = torch.get_num_threads() if threads is None else threads
    block = block or max(1, round(BLOCK_TILES / -(-ow // 4)))
    rc = fn(
        x.data_ptr(), x.stride(2), x.stride(3), h, w, cin, u.data_ptr(), bias.data_ptr(), cout,
        y.data_ptr(), y.stride(1), y.stride(2) * (cout // gc if gc else 1), oh, ow, top, left, int(relu),
        None if hw is None else hw.data_ptr(), None if hb is None else hb.data_ptr(), gc, threads, block, int(generic),
        omp_team() if team else None,
    )  # fmt: skip
    return None if rc else y.permute(0, 3, 1, 2)
