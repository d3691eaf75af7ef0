"""The last step of the ``fused`` backend's heads (model/fast_ggcnn.py, :class:`PhaseHeads`) as a small C loop.

What it computes: GG-CNN's four 2x2 heads at output pixel ``(i, j)`` are ``sum_{e,f} P_ef[i + e, j + f]``, where
``P_ef`` (4 heads) are the products of the 2x2 kernel's tap ``(e, f)`` with convt3's output, held per phase of the
sub-pixel convolution: ``p[q_h][q_w][r_h][r_w][tap][head]`` (16 floats a phase pixel, ``y[s q + r] = phase r at q``).
In torch that takes a shuffle of the 16 channels to full resolution and four shifted adds, all strided copies
whose innermost runs are 4 floats: ~1.8 ms of the heads' ~4.3 ms on one AVX2 core at 300x300. The loop here reads
each phase pixel once and writes the four planar output planes once, ~0.3 ms. The same four float additions in the
same order as the torch path: its results are bit for bit the torch path's (tests/unit/test_fast_ggcnn.py).

Built on first use by model/native.py (the system C compiler, cached by a hash of the source): plain C with gcc/clang
vector extensions and no ``-march`` flag, so one build runs on any CPU of the architecture (the loop is bound by
memory, not arithmetic); checked against the torch formula once per process. :func:`kernel` returns None (the
caller keeps the torch path) without a compiler, when the build or the check fails, or with ``BINGRASP_NATIVE=0``.
"""

from __future__ import annotations

import ctypes
import functools

import torch

from . import native

SOURCE = r"""
typedef float v4 __attribute__((vector_size(16), aligned(4)));
/* out[k][i][j] = sum_{e,f in 0..1} p[(i+e)/s][(j+f)/s][(i+e)%s][(j+f)%s][2e+f][k], rows i0 <= i < i1, 0 <= j < w;
   p holds qw phase cells a row (s*s phase pixels of 16 floats each); out: planes `plane` apart, rows `row` apart. */
void bingrasp_phase_heads_sum(const float *p, float *out, int qw, int s, int i0, int i1, int w, long plane, long row)
{
    const long px = 16, prow = (long)qw * s * s * px, step = (long)(s * s - s + 1) * px;
    for (int i = i0; i < i1; i++) {
        const float *r0 = p + (long)(i / s) * prow + (long)(i % s) * s * px;
        const float *r1 = p + (long)((i + 1) / s) * prow + (long)((i + 1) % s) * s * px;
        float *o0 = out + (long)(i - i0) * row, *o1 = o0 + plane, *o2 = o1 + plane, *o3 = o2 + plane;
        long c0 = 0, c1 = px; /* offsets of columns j and j + 1 in a phase row */
        int b1 = 1;           /* phase of column j + 1 */
        for (int j = 0; j < w; j++) {
            v4 a = *(const v4 *)(r0 + c0) + *(const v4 *)(r0 + c1 + 4);
            a += *(const v4 *)(r1 + c0 + 8);
            a += *(const v4 *)(r1 + c1 + 12);
            o0[j] = a[0]; o1[j] = a[1]; o2[j] = a[2]; o3[j] = a[3];
            c0 = c1;
            if (++b1 == s) { b1 = 0; c1 += step; } else c1 += px;
        }
    }
}
"""


def _reference(p: torch.Tensor, s: int, h: int, w: int) -> torch.Tensor:
    """The torch formula (PhaseHeads' shuffle and shifted adds) for one image: p (Q_h, Q_w * s * s, 16) -> (4, h, w)."""
    qh, qw = p.shape[0], p.shape[1] // (s * s)
    y = p.reshape(qh, qw, s, s, 16).permute(0, 2, 1, 3, 4).reshape(qh * s, qw * s, 16)
    terms = [y[e : e + h, f : f + w, (2 * e + f) * 4 : (2 * e + f + 1) * 4] for e in (0, 1) for f in (0, 1)]
    return (((terms[0] + terms[1]) + terms[2]) + terms[3]).permute(2, 0, 1)


@functools.lru_cache(maxsize=1)
def kernel():
    """The compiled sum (a ctypes function, see :func:`phase_heads_sum`), or None where there is none."""
    lib = native.load("phase_sum", SOURCE)
    fn = getattr(lib, "bingrasp_phase_heads_sum", None) if lib is not None else None
    if fn is None:
        return None
    fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p] + [ctypes.c_int] * 5 + [ctypes.c_long] * 2
    fn.restype = None
    g = torch.Generator().manual_seed(0)
    for s, h, w in ((3, 7, 8), (2, 5, 6)):
        p = torch.randn(h // s + 1, (w // s + 1) * s * s, 16, generator=g)
        out = torch.empty(4, h, w)
        fn(p.data_ptr(), out.data_ptr(), w // s + 1, s, 0, h, w, h * w, w)
        if not torch.equal(out, _reference(p, s, h, w)):
            return None
    return fn


def phase_heads_sum(fn, p: torch.Tensor, out: torch.Tensor, s: int, i0: int = 0) -> None:
    """Heads rows ``i0 .. i0 + rows - 1`` of one image into ``out`` (4, rows, w) float32 (a view will do: columns
    contiguous, any row and plane stride), from its products ``p``: channels-last (1, 16, Q_h, Q_w * s * s) float32,
    so ``(Q_h, Q_w, s, s, 16)`` in memory; needs ``(i0 + rows) // s < Q_h`` and ``w // s < Q_w``."""
    _, rows, w = out.shape
    qh, qw = p.shape[-2], p.shape[-1] // (s * s)
    ok = p.dtype == out.dtype == torch.float32 and p.shape[1] == 16 and p.is_contiguous(memory_format=torch.channels_last)
    if not (ok and out.stride(-1) == 1 and s >= 2 and (i0 + rows) // s < qh and w // s < qw and p.shape[0] == 1):
        raise ValueError(f"phase_heads_sum: products {tuple(p.shape)} and heads {tuple(out.shape)} do not fit")
    fn(p.data_ptr(), out.data_ptr(), qw, s, i0, i0 + rows, w, out.stride(-3), out.stride(-2))
