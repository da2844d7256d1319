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
 * each output element is written exactly once.  No Python API: mpeg4fa loads the library with ctypes and
 * calls it from several threads (ctypes releases the GIL), each on its own block range.
 */
#include <stdint.h>
#include <string.h>

#define MPEG4FA_FILL_VERSION 6
#define FB 16

typedef float v16 __attribute__((vector_size(64)));

int64_t mpeg4fa_fill_version(void) { return MPEG4FA_FILL_VERSION; }

int64_t mpeg4fa_fill_lanes(void) { return FB; }

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(MPEG4FA_NO_CLONES)
#define CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define CLONES
#endif

/* points of vertices [v0, v1) for one block of nf <= 16 frames: orow = row t0 of the output */
static inline __attribute__((always_inline)) void block_points(float *orow, int64_t ldo, int64_t nf,
                                                               const float *wblk, const float *neutral,
                                                               const int64_t *vptr, const int32_t *vt,
                                                               const float *vd, int64_t v0, int64_t v1)
{
    for (int64_t v = v0; v < v1; v++) {
        /* the displacement sum starts at 0 and meets the (larger) neutral coordinate once, at the end, so
           float32 rounding stays at the displacements' scale; two accumulator sets: independent FMA chains
           hide the FMA latency */
        v16 ax = {0}, ay = {0}, az = {0}, bx = {0}, by = {0}, bz = {0};
        int64_t k = vptr[v];
        const int64_t kend = vptr[v + 1];
        for (; k + 1 < kend; k += 2) {
            v16 w, u;
            memcpy(&w, wblk + (int64_t)vt[k] * FB, sizeof w);
            memcpy(&u, wblk + (int64_t)vt[k + 1] * FB, sizeof u);
            const float *d = vd + 3 * k;
            ax += d[0] * w;
            ay += d[1] * w;
            az += d[2] * w;
            bx += d[3] * u;
            by += d[4] * u;
            bz += d[5] * u;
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
        float *p = orow + 3 * v;
        for (int64_t i = 0; i < nf; i++) {
            p[0] = ax[i];
            p[1] = ay[i];
            p[2] = az[i];
            p += ldo;
        }
    }
}

/* weights computed per block from the channel amplitudes (D3, D5):
 *   w[j](t) = s_j * ((clamp(A[ch0_j](t), lo_j, hi_j) - c0_j) + (clamp(A[ch1_j](t), lo_j, hi_j) - c0_j))
 * with the second term only where ch1_j >= 0 and c0_j = clamp(0, lo_j, hi_j); ampT [n_channels][ldamp]
 * float32 (frames zero-padded to a multiple of 16), lo/hi may be -inf/+inf (beyond="extrapolate").
 * wtmp: caller-provided scratch of n_targets * 16 floats (one per thread). */
CLONES
void mpeg4fa_fill_amp(float *out, int64_t ldo, int64_t n_frames, const float *ampT, int64_t ldamp,
                      int64_t n_targets, const int32_t *ch0, const int32_t *ch1, const float *lo,
                      const float *hi, const float *c0, const float *scale, float *wtmp,
                      const float *neutral, const int64_t *vptr, const int32_t *vt, const float *vd,
                      int64_t v0, int64_t v1, int64_t b0, int64_t b1)
{
    for (int64_t b = b0; b < b1; b++) {
        const int64_t t0 = b * FB;
        const int64_t nf = n_frames - t0 < FB ? n_frames - t0 : FB;
        for (int64_t j = 0; j < n_targets; j++) {
            const float l = lo[j], h = hi[j], z = c0[j], s = scale[j];
            const float *a = ampT + (int64_t)ch0[j] * ldamp + t0;
            float *w = wtmp + j * FB;
            for (int i = 0; i < FB; i++) {
                float x = a[i] < l ? l : a[i];
                w[i] = (x > h ? h : x) - z;
            }
            if (ch1[j] >= 0) {
                const float *a1 = ampT + (int64_t)ch1[j] * ldamp + t0;
                for (int i = 0; i < FB; i++) {
                    float x = a1[i] < l ? l : a1[i];
                    w[i] += (x > h ? h : x) - z;
                }
            }
            for (int i = 0; i < FB; i++)
                w[i] *= s;
        }
        block_points(out + t0 * ldo, ldo, nf, wtmp, neutral, vptr, vt, vd, v0, v1);
    }
}
