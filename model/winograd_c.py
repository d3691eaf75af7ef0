"""The C source of model/winograd.py: Winograd F(4x4, 3x3) convolution + bias + ReLU, channels-last, fp32.

``BODY`` is written once and instantiated twice by :func:`source`: with ``__attribute__((target("avx2,fma")))``
(x86 only) and without (the generic path, baseline ISA), the public entry picking one per call with
``__builtin_cpu_supports``. Layouts (floats): input ``x[iy * xrow + ix * xpix + ci]``, output likewise with
``yrow``/``ypix``; transformed weights ``u[cout_p / 16][36][cin_p][16]`` (36 = the 6x6 Winograd positions,
``cin_p`` = cin rounded up to 8, ``cout_p`` to 16, zero padded).
"""

HEAD = r"""
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

typedef float v8 __attribute__((vector_size(32)));
typedef float v8u __attribute__((vector_size(32), aligned(4)));
typedef int v8i __attribute__((vector_size(32)));

typedef struct {
    const float *x; long xrow, xpix; int h, w, cin, cinp;
    const float *u, *bias; int cout, coutp;
    float *y; long yrow, ypix; int oh, ow, pt, pl, relu;
    const float *hw, *hb; int gc; /* heads: per group of gc channels, 16 outputs (hw[gc][16], hb[16]); hw NULL: none */
    int ntx, nty, block, avx2, stream, status;
    int *next; /* shared: the next block of tile rows to take (threads take blocks as they finish one) */
} job;

/* 1-D input transform B^T d (points 0, 1, -1, 2, -2, inf) */
#define BT(d0, d1, d2, d3, d4, d5, w0, w1, w2, w3, w4, w5) do { \
    v8 t0_ = d4 - 4.0f * d2, t1_ = d3 - 4.0f * d1, t2_ = d4 - d2, t3_ = 2.0f * (d3 - d1); \
    w0 = 4.0f * d0 - 5.0f * d2 + d4; w1 = t0_ + t1_; w2 = t0_ - t1_; w3 = t2_ + t3_; w4 = t2_ - t3_; \
    w5 = 4.0f * d1 - 5.0f * d3 + d5; } while (0)
/* 1-D output transform A^T m */
#define AT(m0, m1, m2, m3, m4, m5, o0, o1, o2, o3) do { \
    v8 a_ = m1 + m2, b_ = m1 - m2, c_ = m3 + m4, d_ = m3 - m4; \
    o0 = m0 + a_ + c_; o1 = b_ + 2.0f * d_; o2 = a_ + 4.0f * c_; o3 = b_ + 8.0f * d_ + m5; } while (0)
"""

BODY = r"""
/* V[xi][t][cinp] for the nt tiles from t0 (row-major over ntx tiles a row); tiles nt..ntp-1 zero. */
ATTR static void input_SFX(const job *j, int t0, int nt, int ntp, float *V)
{
    const int cinp = j->cinp, cin = j->cin;
    for (int t = 0; t < ntp; t++) {
        if (t >= nt) {
            for (int xi = 0; xi < 36; xi++) memset(V + ((long)xi * ntp + t) * cinp, 0, sizeof(float) * cinp);
            continue;
        }
        const int ty = (t0 + t) / j->ntx, tx = (t0 + t) % j->ntx, iy0 = 4 * ty - j->pt, ix0 = 4 * tx - j->pl;
        for (int c8 = 0; c8 < cinp; c8 += 8) {
            v8 d[36], e[36];
            for (int r = 0; r < 6; r++)
                for (int c = 0; c < 6; c++) {
                    const int iy = iy0 + r, ix = ix0 + c;
                    v8 v = {0};
                    if (iy >= 0 && iy < j->h && ix >= 0 && ix < j->w) {
                        const float *p = j->x + iy * j->xrow + ix * j->xpix + c8;
                        if (c8 + 8 <= cin) v = *(const v8u *)p;
                        else for (int k = 0; c8 + k < cin; k++) v[k] = p[k];
                    }
                    d[6 * r + c] = v;
                }
            for (int c = 0; c < 6; c++)
                BT(d[c], d[6 + c], d[12 + c], d[18 + c], d[24 + c], d[30 + c],
                   e[c], e[6 + c], e[12 + c], e[18 + c], e[24 + c], e[30 + c]);
            for (int r = 0; r < 6; r++) {
                v8 *q = e + 6 * r, w[6];
                BT(q[0], q[1], q[2], q[3], q[4], q[5], w[0], w[1], w[2], w[3], w[4], w[5]);
                for (int c = 0; c < 6; c++) *(v8 *)(V + ((long)(6 * r + c) * ntp + t) * cinp + c8) = w[c];
            }
        }
    }
}

/* c[6][16] = a[6][k] (rows lda apart) b[k][16]: 12 accumulators, a broadcast, two loads of b per step; where
   vectors are narrower than 8 floats (the generic path), 16 columns as two halves of 6 accumulators. */
#define GEMM_WIDE(K) do { \
    v8 c00 = {0}, c01 = {0}, c10 = {0}, c11 = {0}, c20 = {0}, c21 = {0}; \
    v8 c30 = {0}, c31 = {0}, c40 = {0}, c41 = {0}, c50 = {0}, c51 = {0}; \
    for (int i = 0; i < (K); i++) { \
        const v8 b0 = *(const v8 *)(b + 16 * i), b1 = *(const v8 *)(b + 16 * i + 8); \
        float a0 = a[i], a1 = a[lda + i], a2 = a[2 * lda + i], a3 = a[3 * lda + i], a4 = a[4 * lda + i]; \
        float a5 = a[5 * lda + i]; \
        c00 += a0 * b0; c01 += a0 * b1; c10 += a1 * b0; c11 += a1 * b1; c20 += a2 * b0; c21 += a2 * b1; \
        c30 += a3 * b0; c31 += a3 * b1; c40 += a4 * b0; c41 += a4 * b1; c50 += a5 * b0; c51 += a5 * b1; \
    } \
    o[0] = c00; o[1] = c01; o[2] = c10; o[3] = c11; o[4] = c20; o[5] = c21; \
    o[6] = c30; o[7] = c31; o[8] = c40; o[9] = c41; o[10] = c50; o[11] = c51; } while (0)

ATTR static inline __attribute__((always_inline)) void gemm_SFX(const float *restrict a, const float *restrict b,
                                                                 float *restrict c, int k, int lda)
{
    v8 *o = (v8 *)c;
    if (!WIDE) {
        for (int h = 0; h < 2; h++) {
            v8 c0 = {0}, c1 = {0}, c2 = {0}, c3 = {0}, c4 = {0}, c5 = {0};
            for (int i = 0; i < k; i++) {
                const v8 b0 = *(const v8 *)(b + 16 * i + 8 * h);
                c0 += a[i] * b0; c1 += a[lda + i] * b0; c2 += a[2 * lda + i] * b0;
                c3 += a[3 * lda + i] * b0; c4 += a[4 * lda + i] * b0; c5 += a[5 * lda + i] * b0;
            }
            o[h] = c0; o[2 + h] = c1; o[4 + h] = c2; o[6 + h] = c3; o[8 + h] = c4; o[10 + h] = c5;
        }
    } else if (k == 16) GEMM_WIDE(16); /* GG-CNN's convt3: a fixed count, unrolled */
    else if (k == 32) GEMM_WIDE(32);   /* its heads */
    else GEMM_WIDE(k);
}

/* The 4x4 outputs of tile tg, channels cb..cb+15, from M[xi][6][16] slot q: A^T M A + bias, relu, stored into
   y, or with heads into T[q][16 pixels][gc] (channels cb % gc ..). */
ATTR static void output_SFX(const job *j, const float *M, int q, int tg, int cb, float *T)
{
    const int oy0 = 4 * (tg / j->ntx), ox0 = 4 * (tg % j->ntx);
    for (int h8 = 0; h8 < 16; h8 += 8) {
        v8 t[24], o[16];
        const float *m = M + 16 * q + h8;
        for (int c = 0; c < 6; c++) {
#define MM(r) (*(const v8 *)(m + 96 * (6 * (r) + c)))
            AT(MM(0), MM(1), MM(2), MM(3), MM(4), MM(5), t[c], t[6 + c], t[12 + c], t[18 + c]);
#undef MM
        }
        for (int r = 0; r < 4; r++) {
            v8 *p = t + 6 * r;
            AT(p[0], p[1], p[2], p[3], p[4], p[5], o[4 * r], o[4 * r + 1], o[4 * r + 2], o[4 * r + 3]);
        }
        const int co = cb + h8;
        if (co >= j->cout) return;
        const v8 b = *(const v8u *)(j->bias + co), zero = {0};
        if (T) {
            float *dst = T + 16 * q * j->gc + co % j->gc;
            for (int k = 0; k < 16; k++) {
                v8 v = o[k] + b;
                *(v8 *)(dst + k * j->gc) = j->relu ? (v8)((v8i)v & (v > zero)) : v;
            }
            continue;
        }
        for (int r = 0; r < 4; r++) {
            if (oy0 + r >= j->oh) break;
            for (int c = 0; c < 4; c++) {
                if (ox0 + c >= j->ow) break;
                v8 v = o[4 * r + c] + b;
                if (j->relu) v = (v8)((v8i)v & (v > zero));
                float *dst = j->y + (oy0 + r) * j->yrow + (ox0 + c) * j->ypix + co;
                if (co + 8 <= j->cout) *(v8u *)dst = v;
                else for (int k = 0; co + k < j->cout; k++) dst[k] = v[k];
            }
        }
    }
}

/* The heads of the nq tiles from tg0 (group g): y[pixel][16 g ..] = T[pixel][gc] hw + hb, six pixels at a time. */
ATTR static void heads_SFX(const job *j, const float *T, int nq, int tg0, int g, float *C)
{
    int oy0[6], ox0[6];
    for (int q = 0; q < nq; q++) oy0[q] = 4 * ((tg0 + q) / j->ntx), ox0[q] = 4 * ((tg0 + q) % j->ntx);
    for (int p0 = 0; p0 < 16 * nq; p0 += 6) {
        gemm_SFX(T + p0 * j->gc, j->hw, C, j->gc, j->gc);
        for (int r = 0; r < 6 && p0 + r < 16 * nq; r++) {
            const int p = p0 + r, oy = oy0[p >> 4] + ((p >> 2) & 3), ox = ox0[p >> 4] + (p & 3);
            if (oy >= j->oh || ox >= j->ow) continue;
            float *dst = j->y + oy * j->yrow + ox * j->ypix + 16 * g;
            for (int h8 = 0; h8 < 16; h8 += 8) {
                const v8 v = *(const v8 *)(C + 16 * r + h8) + *(const v8u *)(j->hb + h8);
                if (j->stream) STREAM(dst + h8, v); /* past the caches: 5.9 MB of heads at 300x300 */
                else *(v8u *)(dst + h8) = v;
            }
        }
    }
}

/* Blocks of `block` tile rows, taken one after another from the shared counter until none is left: a block's
   transformed input stays in L2, a 6-tile x
   16-channel slab of the 36 products in L1 while it is transformed back (with heads: a group's gc channels of
   the 6 tiles, then their heads). */
ATTR static void work_SFX(job *j)
{
    const int ntx = j->ntx, cinp = j->cinp, rows = j->block < 1 ? 1 : j->block, gc = j->hw ? j->gc : 16;
    const int ntp_max = (rows * ntx + 5) / 6 * 6;
    float *V = aligned_alloc(32, sizeof(float) * 36 * ntp_max * cinp);
    float *M = aligned_alloc(32, sizeof(float) * (36 * 96 + 96 * gc + 96));
    if (!V || !M) { free(V); free(M); __atomic_fetch_or(&j->status, 1, __ATOMIC_RELAXED); return; }
    float *T = j->hw ? M + 36 * 96 : NULL, *C = M + 36 * 96 + 96 * gc;
    for (;;) {
        const int r = rows * __atomic_fetch_add(j->next, 1, __ATOMIC_RELAXED);
        if (r >= j->nty) break;
        const int r1 = r + rows < j->nty ? r + rows : j->nty;
        const int t0 = r * ntx, nt = (r1 - r) * ntx, ntp = (nt + 5) / 6 * 6;
        input_SFX(j, t0, nt, ntp, V);
        for (int g0 = 0; g0 < j->coutp; g0 += gc)
            for (int s = 0; s < ntp; s += 6) {
                const int nq = nt - s < 6 ? nt - s : 6;
                for (int cb = g0; cb < g0 + gc; cb += 16) {
                    const float *U = j->u + (long)cb * 36 * cinp;
                    for (int xi = 0; xi < 36; xi++)
                        gemm_SFX(V + ((long)xi * ntp + s) * cinp, U + xi * cinp * 16, M + xi * 96, j->cin, cinp);
                    for (int q = 0; q < nq; q++) output_SFX(j, M, q, t0 + s + q, cb, T);
                }
                if (T) heads_SFX(j, T, nq, t0 + s, g0 / gc, C);
            }
    }
    free(V);
    free(M);
    FENCE; /* the streamed stores seen by whoever reads y next */
}
"""

TAIL = r"""
static void run(void *arg)
{
    job *j = arg;
#if defined(__x86_64__) || defined(__i386__)
    if (j->avx2) { work_avx2(j); return; }
#endif
    work_generic(j);
}

static void *run_thread(void *arg)
{
    run(arg);
    return NULL;
}

/* 1 when this CPU takes the AVX2 + FMA path */
int bingrasp_winograd_avx2(void)
{
#if defined(__x86_64__) || defined(__i386__)
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
    return 0;
#endif
}

/* y = relu?(conv3x3(x) + bias), stride 1; output pixel (oy, ox) reads input rows oy - pt .. oy - pt + 2 and
   columns ox - pl .. ox - pl + 2, zero outside h x w. With hw: y holds per pixel, for each group g of gc channels
   (cout / gc of them), the 16 heads hw^T relu(...)[g] + hb instead. Blocks of `block` tile rows shared by
   `threads` threads, each taking the next block when done with one: the team of the OpenMP runtime already in the
   process when `team` is its GOMP_parallel (torch's own threads, awake after its last parallel region, where
   threads of our own would share the cores with them), else pthreads. 0: done. */
int bingrasp_winograd_conv3x3(const float *x, long xrow, long xpix, int h, int w, int cin,
                              const float *u, const float *bias, int cout,
                              float *y, long yrow, long ypix, int oh, int ow, int pt, int pl,
                              int relu, const float *hw, const float *hb, int gc, int threads, int block, int generic,
                              void *team)
{
    enum { MAXT = 64 };
    int next = 0;
    job j = {x, xrow, xpix, h, w, cin, (cin + 7) / 8 * 8, u, bias, cout, (cout + 15) / 16 * 16,
             y, yrow, ypix, oh, ow, pt, pl, relu, hw, hb, gc, (ow + 3) / 4, (oh + 3) / 4, block < 1 ? 1 : block,
             0, 0, 0, &next};
    if (hw && (gc < 16 || gc % 16 || cout % gc)) return 2;
    j.avx2 = !generic && bingrasp_winograd_avx2();
    j.stream = ((unsigned long)y & 31) == 0 && yrow % 8 == 0 && ypix % 8 == 0; /* aligned for streaming stores */
    const int nblocks = (j.nty + j.block - 1) / j.block;
    if (threads > nblocks) threads = nblocks;
    if (threads > MAXT) threads = MAXT;
    if (threads < 1) threads = 1;
    if (team && threads > 1) {
        ((void (*)(void (*)(void *), void *, unsigned, unsigned))team)(run, &j, (unsigned)threads, 0);
        return j.status;
    }
    pthread_t tid[MAXT];
    int started[MAXT];
    for (int i = 1; i < threads; i++) started[i] = pthread_create(&tid[i], NULL, run_thread, &j) == 0;
    run(&j);
    for (int i = 1; i < threads; i++)
        if (started[i]) pthread_join(tid[i], NULL);
    return j.status;
}
"""


def source() -> str:
    """The whole C source: the AVX2 + FMA instance (x86 only), the generic one, the entry points."""
    avx2 = BODY.replace("ATTR", '__attribute__((target("avx2,fma")))').replace("SFX", "avx2").replace("WIDE", "1")
    avx2 = avx2.replace("STREAM(dst + h8, v)", "_mm256_stream_ps(dst + h8, (__m256)v)").replace("FENCE", "_mm_sfence()")
    generic = BODY.replace("ATTR ", "").replace("SFX", "generic").replace("WIDE", "0")
    generic = generic.replace("STREAM(dst + h8, v)", "*(v8 *)(dst + h8) = v").replace("FENCE", "(void)0")
    return f"{HEAD}\n#if defined(__x86_64__) || defined(__i386__)\n{avx2}\n#endif\n{generic}\n{TAIL}"
