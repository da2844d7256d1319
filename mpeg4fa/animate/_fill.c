/* mpeg4fa batch decode kernel (issue 5): Face-frame points of one mesh instance for a range of 16-frame blocks.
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
 * each output element is written exactly once.  Vertices are taken in tiles of VC (their pairs stay in L2 over
 * a super-block of SB blocks) and in groups of 16: a group's 48 coordinate vectors (16 frames each) are staged,
 * transposed in registers (three 16 x 16 transposes) and written as whole 64-byte rows of 16 floats, with
 * streaming (non-temporal) stores where the CPU has them and the rows are 64-byte aligned: the output is
 * written once and not read back, so the stores need not fetch the lines first (measured: a third less time).
 * No Python API: mpeg4fa loads the library with ctypes and calls it from several threads (ctypes releases the
 * GIL), each on its own block range.
 */
#include <stdint.h>
#include <string.h>

#define MPEG4FA_FILL_VERSION 8
#define FB 16          /* frames per block: the SIMD lanes */
#define SB 8           /* blocks whose weights are computed together (a super-block) */
#define VC 512         /* vertices per tile: their pairs (~26 x 16 B each) stay in L2 across a super-block */

typedef float v16 __attribute__((vector_size(64)));

int64_t mpeg4fa_fill_version(void) { return MPEG4FA_FILL_VERSION; }

int64_t mpeg4fa_fill_lanes(void) { return FB; }

/* floats of weight scratch one call needs per target */
int64_t mpeg4fa_fill_scratch_per_target(void) { return SB * FB; }

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(MPEG4FA_NO_CLONES)
#define CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define CLONES
#endif

/* ---- the transposed group store -------------------------------------------------------------------- */

typedef int32_t i16v __attribute__((vector_size(64)));

/* one butterfly stage of a 16 x 16 transpose: swaps bit s of the row index with bit s of the column index
   between rows a (row bit s = 0) and b (row bit s = 1):  a'[c] = c_s ? b[c - s] : a[c],  b'[c] = c_s ? b[c] :
   a[c + s]  (s = 1, 2, 4, 8; the four stages commute) */
#define LO1(c, s) ((c) & (s) ? 16 + (c) - (s) : (c))
#define HI1(c, s) ((c) & (s) ? 16 + (c) : (c) + (s))
#define MASK(F, s) {F(0, s), F(1, s), F(2, s), F(3, s), F(4, s), F(5, s), F(6, s), F(7, s), F(8, s), F(9, s), \
                    F(10, s), F(11, s), F(12, s), F(13, s), F(14, s), F(15, s)}
#define STAGE(m, s)                                                                                      \
    do {                                                                                                 \
        const i16v lo = MASK(LO1, s), hi = MASK(HI1, s);                                                 \
        for (int r = 0; r < 16; r++)                                                                     \
            if (!(r & (s))) {                                                                            \
                const v16 a = m[r], b = m[r + (s)];                                                      \
                m[r] = __builtin_shuffle(a, b, lo);                                                      \
                m[r + (s)] = __builtin_shuffle(a, b, hi);                                                \
            }                                                                                            \
    } while (0)

/* m[16] (row r = staged vector r, lanes = frames) -> m[i] = the 16 staged values of frame i */
static inline __attribute__((always_inline)) void transpose16(v16 *m)
{
    STAGE(m, 1);
    STAGE(m, 2);
    STAGE(m, 4);
    STAGE(m, 8);
}

/* a whole group (16 vertices x 3 coordinates = 48 floats per frame, 16 frames) from the stage to o (row i at
   o + i * ldo); STORE(p, v) writes the 64 bytes of v to p */
#define GROUP_STORE(STORE)                                                                               \
    for (int q = 0; q < 3; q++) {                                                                        \
        v16 m[16];                                                                                       \
        memcpy(m, stage + q * 16 * FB, sizeof m);                                                        \
        transpose16(m);                                                                                  \
        for (int i = 0; i < 16; i++)                                                                     \
            STORE(o + i * ldo + 16 * q, m[i]);                                                           \
    }

#define STORE_PLAIN(p, v) memcpy((p), &(v), sizeof(v16))

static void group_store_plain(float *o, int64_t ldo, const float *stage) { GROUP_STORE(STORE_PLAIN) }

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(MPEG4FA_NO_STREAM)
#include <immintrin.h>
#define HAVE_STREAM 1
/* o 64-byte aligned, ldo a multiple of 16 */
#define STORE_NT512(p, v) _mm512_stream_ps((p), (__m512)(v))
#define STORE_NT256(p, v)                                                                                \
    do {                                                                                                 \
        const v16 v_ = (v);                                                                              \
        __m256 h0_, h1_;                                                                                 \
        memcpy(&h0_, &v_, 32);                                                                           \
        memcpy(&h1_, (const char *)&v_ + 32, 32);                                                        \
        _mm256_stream_ps((p), h0_);                                                                      \
        _mm256_stream_ps((p) + 8, h1_);                                                                  \
    } while (0)
__attribute__((target("avx512f"), noinline)) static void group_store_nt512(float *o, int64_t ldo,
                                                                           const float *stage)
{
    GROUP_STORE(STORE_NT512)
}
__attribute__((target("avx2"), noinline)) static void group_store_nt256(float *o, int64_t ldo, const float *stage)
{
    GROUP_STORE(STORE_NT256)
}
/* 2: 512-bit streaming stores, 1: 256-bit, 0: none */
static int stream_level(void)
{
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx512f"))
        return 2;
    if (__builtin_cpu_supports("avx2"))
        return 1;
    return 0;
}
#else
#define HAVE_STREAM 0
static int stream_level(void) { return 0; }
#endif

/* the streaming level this build and CPU have (2: 512-bit, 1: 256-bit, 0: plain stores only) */
int64_t mpeg4fa_fill_stream_level(void) { return stream_level(); }

/* ---- the accumulation -------------------------------------------------------------------------------- */

/* points of vertices [c0, c1) for one block of nf <= 16 frames: orow = row t0 of the output.  Groups of 16
   start at va + 16k (the first group of the range may be shorter: [c0, va) when c0 < va); a whole group
   (16 vertices, 16 frames) is stored transposed, streamed when stream > 0 (then o is 64-byte aligned), other
   groups element by element */
static inline __attribute__((always_inline)) void block_points(float *orow, int64_t ldo, int64_t nf,
                                                               const float *wblk, const float *neutral,
                                                               const int64_t *vptr, const int32_t *vt,
                                                               const float *vd, int64_t c0, int64_t c1,
                                                               int64_t va, int stream)
{
    float stage[48 * FB] __attribute__((aligned(64)));
    int64_t g0 = c0;
    while (g0 < c1) {
        int64_t g1 = g0 < va ? va : g0 + 16;
        if (g1 > c1)
            g1 = c1;
        const int64_t ng = g1 - g0;
        for (int64_t u = 0; u < ng; u++) {
            const int64_t v = g0 + u;
            /* the displacement sum starts at 0 and meets the (larger) neutral coordinate once, at the end, so
               float32 rounding stays at the displacements' scale; two accumulator sets: independent FMA
               chains hide the FMA latency */
            v16 ax = {0}, ay = {0}, az = {0}, bx = {0}, by = {0}, bz = {0};
            int64_t k = vptr[v];
            const int64_t kend = vptr[v + 1];
            for (; k + 1 < kend; k += 2) {
                v16 w, q;
                memcpy(&w, wblk + (int64_t)vt[k] * FB, sizeof w);
                memcpy(&q, wblk + (int64_t)vt[k + 1] * FB, sizeof q);
                const float *d = vd + 3 * k;
                ax += d[0] * w;
                ay += d[1] * w;
                az += d[2] * w;
                bx += d[3] * q;
                by += d[4] * q;
                bz += d[5] * q;
            }
            if (k < kend) {
                v16 w;
                memcpy(&w, wblk + (int64_t)vt[k] * FB, sizeof w);
                const float *d = vd + 3 * k;
                ax += d[0] * w;
                ay += d[1] * w;
                az += d[2] * w;
            }
            ax += bx;
            ay += by;
            az += bz;
            ax += neutral[3 * v];
            ay += neutral[3 * v + 1];
            az += neutral[3 * v + 2];
            memcpy(stage + (3 * u) * FB, &ax, sizeof ax);
            memcpy(stage + (3 * u + 1) * FB, &ay, sizeof ay);
            memcpy(stage + (3 * u + 2) * FB, &az, sizeof az);
        }
        float *o = orow + 3 * g0;
        if (ng == 16 && nf == FB) {
#if HAVE_STREAM
            if (stream == 2)
                group_store_nt512(o, ldo, stage);
            else if (stream == 1)
                group_store_nt256(o, ldo, stage);
            else
#endif
                group_store_plain(o, ldo, stage);
        } else {
            for (int64_t i = 0; i < nf; i++)
                for (int64_t m = 0; m < 3 * ng; m++)
                    o[i * ldo + m] = stage[m * FB + i];
        }
        g0 = g1;
    }
}

static inline __attribute__((always_inline)) float clampf(float x, float l, float h)
{
    x = x < l ? l : x;
    return x > h ? h : x;
}

/* weights of block b (D3, D5):
 *   w[j](t) = s_j * ((clamp(A[ch0_j](t), lo_j, hi_j) - c0_j) + (clamp(A[ch1_j](t), lo_j, hi_j) - c0_j))
 * with the second term only where ch1_j >= 0 and c0_j = clamp(0, lo_j, hi_j) */
static inline __attribute__((always_inline)) void block_weights(float *wt, int64_t b, const float *ampT,
                                                                int64_t ldamp, int64_t n_targets,
                                                                const int32_t *ch0, const int32_t *ch1,
                                                                const float *lo, const float *hi,
                                                                const float *c0, const float *scale)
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

/* out rows [16 b0, min(16 b1, n_frames)) for vertices [v0, v1), weights from the channel amplitudes: ampT
 * [n_channels][ldamp] float32 (frames zero-padded to a multiple of 16), lo/hi may be -inf/+inf
 * (beyond="extrapolate").  wtmp: caller-provided scratch of n_targets * mpeg4fa_fill_scratch_per_target()
 * floats (one per thread).  flags bit 0: streaming stores allowed; bits 1-2: at most that streaming level
 * (0: no cap; 1: 256-bit stores even where 512-bit ones exist, so tests reach that path too). */
CLONES
void mpeg4fa_fill_amp(float *out, int64_t ldo, int64_t n_frames, const float *ampT, int64_t ldamp,
                      int64_t n_targets, const int32_t *ch0, const int32_t *ch1, const float *lo,
                      const float *hi, const float *c0, const float *scale, float *wtmp,
                      const float *neutral, const int64_t *vptr, const int32_t *vt, const float *vd,
                      int64_t v0, int64_t v1, int64_t b0, int64_t b1, int64_t flags)
{
    /* streaming needs every row's group starts on 64-byte boundaries: rows a multiple of 16 floats apart, and
       the first whole group at va, the first vertex from v0 whose 3 va floats put it on a boundary */
    int stream = (flags & 1) && ldo % 16 == 0 && ((uintptr_t)out & 3) == 0 ? stream_level() : 0;
    const int cap = (int)((flags >> 1) & 3);
    if (cap && stream > cap)
        stream = cap;
    int64_t va = v0;
    if (stream) {
        const int64_t a = (int64_t)(((uintptr_t)(out + 3 * v0) >> 2) & 15);
        int64_t h = 0;
        while ((a + 3 * h) % 16)
            h++;
        va = v0 + h;
    }
    for (int64_t s0 = b0; s0 < b1; s0 += SB) {
        const int64_t s1 = s0 + SB < b1 ? s0 + SB : b1;
        for (int64_t b = s0; b < s1; b++)
            block_weights(wtmp + (b - s0) * n_targets * FB, b, ampT, ldamp, n_targets, ch0, ch1, lo, hi, c0,
                          scale);
        /* tiles [v0, va + VC), [va + VC, va + 2 VC), ...: each block of the super-block over one tile */
        for (int64_t c = v0; c < v1;) {
            int64_t ce = (c < va ? va : c) + VC;
            if (ce > v1)
                ce = v1;
            for (int64_t b = s0; b < s1; b++) {
                const int64_t t0 = b * FB;
                const int64_t nf = n_frames - t0 < FB ? n_frames - t0 : FB;
                block_points(out + t0 * ldo, ldo, nf, wtmp + (b - s0) * n_targets * FB, neutral, vptr, vt, vd,
                             c, ce, va, stream);
            }
            c = ce;
        }
    }
#if HAVE_STREAM
    if (stream)
        _mm_sfence();   /* the streamed rows are visible before the caller reads them */
#endif
}
