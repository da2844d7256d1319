/* mpeg4fa batch decode kernel (issues 5, 20): Face-frame points of one mesh instance for a range of 16-frame
 * blocks.
 *
 *   out[t, 3v + c] = neutral[3v + c] + sum_{k in vptr[v] .. vptr[v+1]} vd[k, c] * w[t, vt[k]]
 *
 * which is D3's  p_v(t) = p_v + sum_j s_f * l_j(P_t) * D_j,v  over the pairs (vertex v, target j) of every
 * FaceDefMesh interval that moves v, the weights w = s_f * l_j(P_t) computed here per block from the channel
 * amplitudes (mpeg4fa_fill_amp).  Layout (C-contiguous, built by mpeg4fa/animate/kernel.py):
 *
 *   w         [n_targets][16] float32            weights of the block's 16 frames per target, computed per
 *                                                block from the channel amplitudes (in the worker thread)
 *   neutral   [n_vertices * 3] float32           neutral points in the output frame (D9)
 *   vptr      [n_vertices + 1] int64             per vertex: its (target, displacement) pairs (CSR)
 *   vt        [nnz] int32                        target of pair k
 *   vd        [nnz][3] float32                   displacement of pair k, output-frame units per weight unit
 *
 * Frames are the SIMD lanes (16 per block), so the accumulation needs no gathers and no horizontal sums, and
 * each output element is written exactly once.  The block's 16 frames are NH vectors of W lanes; vertices go in
 * groups of W: a group's 3W coordinate vectors are staged, transposed in registers (W x W) and written as whole
 * rows of W floats, with streaming (non-temporal) stores where allowed and the rows are aligned.
 *
 * Variants (issue 20), compiled from the one body below and chosen at run time by the CPU's features:
 *
 *   3 "avx512"   W = 16 (one zmm per block), two accumulator sets (32 registers), 512-bit streaming stores
 *   2 "avx2"     W = 8, NH = 2 (two ymm per block, one accumulator set: 16 registers), 256-bit streaming stores
 *   1 "generic"  W = 8, NH = 2 with the compiler's baseline vectors (SSE2 on x86-64, NEON, ...), plain stores
 *
 * The tile sizes are arguments (mpeg4fa/animate/kernel.py sizes them from the caches read at run time): vertices
 * per tile (their pairs stay in L2 over a super-block) and blocks per super-block (weights computed together).
 * No Python API: mpeg4fa loads the library with ctypes and calls it from several threads (ctypes releases the
 * GIL), each on its own block range.
 */
#ifndef MPEG4FA_FILL_BODY
#include <stdint.h>
#include <string.h>

#define MPEG4FA_FILL_VERSION 10
#define FB 16          /* frames per block */
#define MAX_SB 64      /* the most blocks per super-block (scratch: n_targets * FB * sb floats) */

int64_t mpeg4fa_fill_version(void) { return MPEG4FA_FILL_VERSION; }

int64_t mpeg4fa_fill_lanes(void) { return FB; }

/* floats of weight scratch one call needs per target and block of a super-block */
int64_t mpeg4fa_fill_scratch_per_target(void) { return FB; }

int64_t mpeg4fa_fill_max_superblock(void) { return MAX_SB; }

static inline __attribute__((always_inline)) float clampf(float x, float l, float h)
{
    x = x < l ? l : x;
    return x > h ? h : x;
}

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(MPEG4FA_NO_SIMD_VARIANTS)
#define HAVE_X86_VARIANTS 1
#include <immintrin.h>
#else
#define HAVE_X86_VARIANTS 0
#endif

/* one butterfly stage of a W x W transpose: swaps bit s of the row index with bit s of the column index between
   rows a (row bit s = 0) and b (row bit s = 1):  a'[c] = c_s ? b[c - s] : a[c],  b'[c] = c_s ? b[c] : a[c + s]
   (s = 1, 2, 4, ...; the stages commute) */
#define LO1(c, s) ((c) & (s) ? WL + (c) - (s) : (c))
#define HI1(c, s) ((c) & (s) ? WL + (c) : (c) + (s))

/* ---- the variants: the body below, included once per variant ------------------------------------------- */

#define MPEG4FA_FILL_BODY 1

#define SUFFIX generic
#define WL 8
#define TARGET
#define STREAM_W 0
#include "_fill.c"
#undef SUFFIX
#undef WL
#undef TARGET
#undef STREAM_W

#if HAVE_X86_VARIANTS
#define SUFFIX avx2
#define WL 8
#define TARGET __attribute__((target("avx2,fma")))
#define STREAM_W 8
#include "_fill.c"
#undef SUFFIX
#undef WL
#undef TARGET
#undef STREAM_W

#define SUFFIX avx512
#define WL 16
#define TARGET __attribute__((target("avx512f,avx2,fma")))
#define STREAM_W 16
#include "_fill.c"
#undef SUFFIX
#undef WL
#undef TARGET
#undef STREAM_W
#endif

#undef MPEG4FA_FILL_BODY

/* ---- dispatch ---------------------------------------------------------------------------------------- */

/* bit v set: variant v (1 generic, 2 avx2, 3 avx512) runs on this build and CPU */
int64_t mpeg4fa_fill_variants(void)
{
    int64_t m = 1 << 1;
#if HAVE_X86_VARIANTS
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"))
        m |= 1 << 2;
    if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"))
        m |= 1 << 3;
#endif
    return m;
}

/* the widest variant this build and CPU run */
int64_t mpeg4fa_fill_best_variant(void)
{
    const int64_t m = mpeg4fa_fill_variants();
    return m & (1 << 3) ? 3 : m & (1 << 2) ? 2 : 1;
}

/* lanes of one vector of a variant (rows of that many floats are stored whole; streaming aligns to them) */
int64_t mpeg4fa_fill_variant_lanes(int64_t variant)
{
    return variant == 3 ? 16 : 8;
}

/* streaming stores of a variant: their width in bits (0: plain stores only) */
int64_t mpeg4fa_fill_stream_bits(int64_t variant)
{
#if HAVE_X86_VARIANTS
    return variant == 3 ? 512 : variant == 2 ? 256 : 0;
#else
    (void)variant;
    return 0;
#endif
}

/* the streaming level of the best variant (2: 512-bit, 1: 256-bit, 0: plain stores only) */
int64_t mpeg4fa_fill_stream_level(void)
{
    const int64_t b = mpeg4fa_fill_stream_bits(mpeg4fa_fill_best_variant());
    return b == 512 ? 2 : b == 256 ? 1 : 0;
}

/* one frame (FaceModel.deform, mpeg4fa/animate/single.py): out[3v + c] = neutral[3v + c] + sum over the targets j
 * with w[j] != 0 of w[j] * d[k][c] for the pairs k of target j (off[j] .. off[j + 1]) that move vertex idx[k];
 * the sums in double (acc: caller's scratch of n3 doubles), met with the neutral point once.  Target-major: only
 * the targets whose weight is non-zero in this frame cost anything.  Returns 1 if an output is not finite. */
int64_t mpeg4fa_deform_frame(float *out, const float *neutral, int64_t n3, double *acc, int64_t n_targets,
                             const double *w, const int64_t *off, const int32_t *idx, const float *d)
{
    memset(acc, 0, (size_t)n3 * sizeof(double));
    for (int64_t j = 0; j < n_targets; j++) {
        const double wj = w[j];
        if (wj == 0.0)
            continue;
        for (int64_t k = off[j]; k < off[j + 1]; k++) {
            double *p = acc + 3 * (int64_t)idx[k];
            const float *dk = d + 3 * k;
            p[0] += wj * dk[0];
            p[1] += wj * dk[1];
            p[2] += wj * dk[2];
        }
    }
    int64_t bad = 0;
    for (int64_t i = 0; i < n3; i++) {
        const float x = (float)((double)neutral[i] + acc[i]);
        out[i] = x;
        bad |= !(x - x == 0.0f);
    }
    return bad;
}

/* one frame's Transform chain on a mesh instance: out[v] = L in[v] + o for n points (L row-major in m[0..8], o in
 * m[9..11], double arithmetic); out may be in.  Returns 1 if an output is not finite. */
int64_t mpeg4fa_affine_points(float *out, const float *in, int64_t n, const double *m)
{
    int64_t bad = 0;
    for (int64_t v = 0; v < n; v++) {
        const double x = in[3 * v], y = in[3 * v + 1], z = in[3 * v + 2];
        const float a = (float)(m[0] * x + m[1] * y + m[2] * z + m[9]);
        const float b = (float)(m[3] * x + m[4] * y + m[5] * z + m[10]);
        const float c = (float)(m[6] * x + m[7] * y + m[8] * z + m[11]);
        out[3 * v] = a;
        out[3 * v + 1] = b;
        out[3 * v + 2] = c;
        bad |= !(a - a == 0.0f) | !(b - b == 0.0f) | !(c - c == 0.0f);
    }
    return bad;
}

/* out rows [16 b0, min(16 b1, n_frames)) for vertices [v0, v1), weights from the channel amplitudes: ampT
 * [n_channels][ldamp] float32 (frames zero-padded to a multiple of 16), lo/hi may be -inf/+inf
 * (beyond="extrapolate").  wtmp: caller-provided scratch of n_targets * 16 * sb floats (one per thread).
 * flags bit 0: streaming stores allowed; bits 1-2: the variant (0: the best this CPU runs; one it cannot run
 * is replaced by the best).  vc: vertices per tile (> 0), sb: blocks per super-block (1..MAX_SB).  Returns 0
 * when every point written is finite, 1 when one may not be (D10: the caller then checks the points). */
int64_t mpeg4fa_fill_amp(float *out, int64_t ldo, int64_t n_frames, const float *ampT, int64_t ldamp,
                      int64_t n_targets, const int32_t *ch0, const int32_t *ch1, const float *lo,
                      const float *hi, const float *c0, const float *scale, float *wtmp,
                      const float *neutral, const int64_t *vptr, const int32_t *vt, const float *vd,
                      int64_t v0, int64_t v1, int64_t b0, int64_t b1, int64_t flags, int64_t vc, int64_t sb)
{
    int64_t variant = (flags >> 1) & 3;
    if (variant == 0 || !(mpeg4fa_fill_variants() & (1 << variant)))
        variant = mpeg4fa_fill_best_variant();
    const int stream = (int)(flags & 1);
    if (vc < 1)
        vc = 512;
    vc = (vc + 15) & ~(int64_t)15;   /* tiles of whole groups */
    if (sb < 1)
        sb = 1;
    if (sb > MAX_SB)
        sb = MAX_SB;
#if HAVE_X86_VARIANTS
    if (variant == 3)
        return fill_avx512(out, ldo, n_frames, ampT, ldamp, n_targets, ch0, ch1, lo, hi, c0, scale, wtmp, neutral,
                           vptr, vt, vd, v0, v1, b0, b1, stream, vc, sb);
    if (variant == 2)
        return fill_avx2(out, ldo, n_frames, ampT, ldamp, n_targets, ch0, ch1, lo, hi, c0, scale, wtmp, neutral,
                         vptr, vt, vd, v0, v1, b0, b1, stream, vc, sb);
#endif
    return fill_generic(out, ldo, n_frames, ampT, ldamp, n_targets, ch0, ch1, lo, hi, c0, scale, wtmp, neutral,
                        vptr, vt, vd, v0, v1, b0, b1, 0, vc, sb);
}

#else /* ==== MPEG4FA_FILL_BODY: one variant (SUFFIX, WL lanes per vector, TARGET, STREAM_W) ==================== */

#define CAT2(a, b) a##_##b
#define CAT(a, b) CAT2(a, b)
#define VT CAT(vec, SUFFIX)
#define IT CAT(ivec, SUFFIX)
#define NH (FB / WL)           /* vectors per 16-frame block */

typedef float VT __attribute__((vector_size(4 * WL)));
typedef int32_t IT __attribute__((vector_size(4 * WL)));

#if WL == 16
#define MASK(F, s) {F(0, s), F(1, s), F(2, s), F(3, s), F(4, s), F(5, s), F(6, s), F(7, s), F(8, s), F(9, s), \
                    F(10, s), F(11, s), F(12, s), F(13, s), F(14, s), F(15, s)}
#else
#define MASK(F, s) {F(0, s), F(1, s), F(2, s), F(3, s), F(4, s), F(5, s), F(6, s), F(7, s)}
#endif

#define STAGE(m, s)                                                                                      \
    do {                                                                                                 \
        const IT lo_ = MASK(LO1, s), hi_ = MASK(HI1, s);                                                 \
        for (int r = 0; r < WL; r++)                                                                     \
            if (!(r & (s))) {                                                                            \
                const VT a_ = m[r], b_ = m[r + (s)];                                                     \
                m[r] = __builtin_shuffle(a_, b_, lo_);                                                   \
                m[r + (s)] = __builtin_shuffle(a_, b_, hi_);                                             \
            }                                                                                            \
    } while (0)

/* m[WL] (row r = staged vector r, lanes = frames) -> m[i] = the WL staged values of frame i */
TARGET static inline __attribute__((always_inline)) void CAT(transpose, SUFFIX)(VT *m)
{
    STAGE(m, 1);
    STAGE(m, 2);
    STAGE(m, 4);
#if WL == 16
    STAGE(m, 8);
#endif
}

#undef MASK
#undef STAGE

/* a whole group (WL vertices x 3 coordinates, 16 frames) from the stage [3 WL][16] to o (frame i's row at
   o + i * ldo): per half h and coordinate triple q one WL x WL transpose */
TARGET static inline __attribute__((always_inline)) void CAT(group_store, SUFFIX)(float *o, int64_t ldo,
                                                                                   const float *stage,
                                                                                   int stream)
{
    for (int h = 0; h < NH; h++)
        for (int q = 0; q < 3; q++) {
            VT m[WL];
            for (int r = 0; r < WL; r++)
                memcpy(&m[r], stage + (q * WL + r) * FB + h * WL, sizeof(VT));
            CAT(transpose, SUFFIX)(m);
            float *base = o + (int64_t)h * WL * ldo + WL * q;
#if STREAM_W == 16
            if (stream) {
                for (int i = 0; i < WL; i++)
                    _mm512_stream_ps(base + i * ldo, (__m512)m[i]);
                continue;
            }
#elif STREAM_W == 8
            if (stream) {
                for (int i = 0; i < WL; i++)
                    _mm256_stream_ps(base + i * ldo, (__m256)m[i]);
                continue;
            }
#endif
            for (int i = 0; i < WL; i++)
                memcpy(base + i * ldo, &m[i], sizeof(VT));
        }
    (void)stream;
}

/* points of vertices [c0, c1) for one block of nf <= 16 frames: orow = row t0 of the output.  Groups of WL
   start at va + WL k (the first group of the range may be shorter: [c0, va) when c0 < va); a whole group
   (WL vertices, 16 frames) is stored transposed (streamed when stream: then its rows are aligned), other
   groups element by element */
TARGET static inline __attribute__((always_inline)) void CAT(block_points, SUFFIX)(
    float *orow, int64_t ldo, int64_t nf, const float *wblk, const float *neutral, const int64_t *vptr,
    const int32_t *vt, const float *vd, int64_t c0, int64_t c1, int64_t va, int stream, VT *chk)
{
    float stage[3 * WL * FB] __attribute__((aligned(64)));
    int64_t g0 = c0;
    while (g0 < c1) {
        int64_t g1 = g0 < va ? va : g0 + WL;
        if (g1 > c1)
            g1 = c1;
        const int64_t ng = g1 - g0;
        if (nf == FB && !stream) {
            /* the lines the next group will store to, fetched for ownership while this one computes: the
               stores then find them in cache (measured: a tenth less time on an AVX2 EPYC; streaming stores
               need no fetch) */
            const float *pf = orow + 3 * g1;
            for (int i = 0; i < FB; i++) {
                for (int off = 0; off < 3 * WL; off += 16)
                    __builtin_prefetch(pf + i * ldo + off, 1, 3);
                __builtin_prefetch(pf + i * ldo + 3 * WL - 1, 1, 3);
            }
        }
        for (int64_t u = 0; u < ng; u++) {
            const int64_t v = g0 + u;
            /* the displacement sum starts at 0 and meets the (larger) neutral coordinate once, at the end, so
               float32 rounding stays at the displacements' scale */
            int64_t k = vptr[v];
            const int64_t kend = vptr[v + 1];
            VT ax[NH], ay[NH], az[NH];
            for (int h = 0; h < NH; h++)
                ax[h] = ay[h] = az[h] = (VT){0};
            /* two accumulator sets (even and odd pairs): 6 NH independent FMA chains hide the FMA latency;
               each displacement broadcast serves the NH vectors of the block */
            VT bx[NH], by[NH], bz[NH];
            for (int h = 0; h < NH; h++)
                bx[h] = by[h] = bz[h] = (VT){0};
            for (; k + 1 < kend; k += 2) {
                const float *d = vd + 3 * k;
                const float *wr = wblk + (int64_t)vt[k] * FB, *qr = wblk + (int64_t)vt[k + 1] * FB;
                for (int h = 0; h < NH; h++) {
                    VT w;
                    memcpy(&w, wr + h * WL, sizeof w);
                    ax[h] += d[0] * w;
                    ay[h] += d[1] * w;
                    az[h] += d[2] * w;
                }
                for (int h = 0; h < NH; h++) {
                    VT q;
                    memcpy(&q, qr + h * WL, sizeof q);
                    bx[h] += d[3] * q;
                    by[h] += d[4] * q;
                    bz[h] += d[5] * q;
                }
            }
            for (int h = 0; h < NH; h++) {
                ax[h] += bx[h];
                ay[h] += by[h];
                az[h] += bz[h];
            }
            /* the last pair of an odd count */
            for (; k < kend; k++) {
                const float *d = vd + 3 * k;
                const float *wr = wblk + (int64_t)vt[k] * FB;
                for (int h = 0; h < NH; h++) {
                    VT w;
                    memcpy(&w, wr + h * WL, sizeof w);
                    ax[h] += d[0] * w;
                    ay[h] += d[1] * w;
                    az[h] += d[2] * w;
                }
            }
            for (int h = 0; h < NH; h++) {
                /* the finiteness check (D10): the sums of the displacements only (the neutral points are finite,
                   checked when the plan is built); a non-finite lane makes chk non-finite for good (a finite
                   overflow of chk alone makes the caller check the points themselves) */
                chk[h] += ax[h] + ay[h] + az[h];
                ax[h] += neutral[3 * v];
                ay[h] += neutral[3 * v + 1];
                az[h] += neutral[3 * v + 2];
                memcpy(stage + (3 * u) * FB + h * WL, &ax[h], sizeof(VT));
                memcpy(stage + (3 * u + 1) * FB + h * WL, &ay[h], sizeof(VT));
                memcpy(stage + (3 * u + 2) * FB + h * WL, &az[h], sizeof(VT));
            }
        }
        float *o = orow + 3 * g0;
        if (ng == WL && nf == FB) {
            CAT(group_store, SUFFIX)(o, ldo, stage, stream);
        } else {
            for (int64_t i = 0; i < nf; i++)
                for (int64_t m = 0; m < 3 * ng; m++)
                    o[i * ldo + m] = stage[m * FB + i];
        }
        g0 = g1;
    }
}

/* weights of block b (D3, D5):
 *   w[j](t) = s_j * ((clamp(A[ch0_j](t), lo_j, hi_j) - c0_j) + (clamp(A[ch1_j](t), lo_j, hi_j) - c0_j))
 * with the second term only where ch1_j >= 0 and c0_j = clamp(0, lo_j, hi_j) */
TARGET static inline __attribute__((always_inline)) void CAT(block_weights, SUFFIX)(
    float *wt, int64_t b, const float *ampT, int64_t ldamp, int64_t n_targets, const int32_t *ch0,
    const int32_t *ch1, const float *lo, const float *hi, const float *c0, const float *scale)
{
    const int64_t t0 = b * FB;
    for (int64_t j = 0; j < n_targets; j++) {
        const float l = lo[j], h = hi[j], z = c0[j], s = scale[j];
        const float *a = ampT + (int64_t)ch0[j] * ldamp + t0;
        float *w = wt + j * FB;
        for (int i = 0; i < FB; i++)
            w[i] = clampf(a[i], l, h) - z;
        if (ch1[j] >= 0) {
            const float *a1 = ampT + (int64_t)ch1[j] * ldamp + t0;
            for (int i = 0; i < FB; i++)
                w[i] += clampf(a1[i], l, h) - z;
        }
        for (int i = 0; i < FB; i++)
            w[i] *= s;
    }
}

TARGET __attribute__((noinline)) static int64_t CAT(fill, SUFFIX)(
    float *out, int64_t ldo, int64_t n_frames, const float *ampT, int64_t ldamp, int64_t n_targets,
    const int32_t *ch0, const int32_t *ch1, const float *lo, const float *hi, const float *c0, const float *scale,
    float *wtmp, const float *neutral, const int64_t *vptr, const int32_t *vt, const float *vd, int64_t v0,
    int64_t v1, int64_t b0, int64_t b1, int stream, int64_t vc, int64_t sb)
{
    /* streaming needs every row's group starts on WL-float boundaries: rows a multiple of WL floats apart, and
       the first whole group at va, the first vertex from v0 whose 3 va floats put it on a boundary */
    stream = STREAM_W && stream && ldo % WL == 0 && ((uintptr_t)out & 3) == 0;
    int64_t va = v0;
    if (stream) {
        const int64_t a = (int64_t)(((uintptr_t)(out + 3 * v0) >> 2) & (WL - 1));
        int64_t h = 0;
        while ((a + 3 * h) % WL)
            h++;
        va = v0 + h;
    }
    VT chk[NH];
    for (int h = 0; h < NH; h++)
        chk[h] = (VT){0};
    for (int64_t s0 = b0; s0 < b1; s0 += sb) {
        const int64_t s1 = s0 + sb < b1 ? s0 + sb : b1;
        for (int64_t b = s0; b < s1; b++)
            CAT(block_weights, SUFFIX)(wtmp + (b - s0) * n_targets * FB, b, ampT, ldamp, n_targets, ch0, ch1,
                                       lo, hi, c0, scale);
        /* tiles [v0, va + vc), [va + vc, va + 2 vc), ...: each block of the super-block over one tile */
        for (int64_t c = v0; c < v1;) {
            int64_t ce = (c < va ? va : c) + vc;
            if (ce > v1)
                ce = v1;
            for (int64_t b = s0; b < s1; b++) {
                const int64_t t0 = b * FB;
                const int64_t nf = n_frames - t0 < FB ? n_frames - t0 : FB;
                CAT(block_points, SUFFIX)(out + t0 * ldo, ldo, nf, wtmp + (b - s0) * n_targets * FB, neutral,
                                          vptr, vt, vd, c, ce, va, stream, chk);
            }
            c = ce;
        }
    }
#if STREAM_W
    if (stream)
        _mm_sfence();   /* the streamed rows are visible before the caller reads them */
#endif
    /* 1: some lane of chk is not finite (an output may be: the caller checks the points), 0: all finite.  The
       lanes of frames beyond n_frames summed zero weights: finite. */
    float lanes[FB];
    for (int h = 0; h < NH; h++)
        memcpy(lanes + h * WL, &chk[h], sizeof(VT));
    int64_t bad = 0;
    for (int i = 0; i < FB; i++)
        bad |= !(lanes[i] - lanes[i] == 0.0f);
    return bad;
}

#undef VT
#undef IT
#undef NH
#undef CAT
#undef CAT2
#endif
