/* mpeg4fa FBA bitstream kernel: runs of predictive (inter) planes with low-level FAPs only
 * (MPEG4-FBA.md §7.2-§7.7, DECISIONS.md D15).  Plain C, loaded with ctypes (no Python API).
 *
 * mpeg4fa_fba_inter decodes consecutive inter planes from bit position `pos` of `data` (nbits real bits,
 * followed by at least 8 zero bytes) and stops, without consuming it, before anything else: an intra plane,
 * a start code prefix at the next byte boundary, a plane with another paramset mask, fewer than `margin`
 * bits left in a window that is not the end of the stream, or any error (the Python decoder then decodes
 * that plane itself and reports the error exactly).  Each model (one row of R, W entries: the cumulative
 * table reversed, r[j] = c[n-j]) is used once per plane, so the adaptations are applied after the whole
 * segment decoded: a plane that fails leaves the models untouched.
 */
#include <stdint.h>
#include <string.h>

#define TOP 65535
#define Q1 16384
#define HALF 32768
#define Q3 49152
#define MAXF 16383
#define ZRUN 22
#define REWIND 14
#define MAXLOW 68

int64_t mpeg4fa_fba_version(void) { return 2; }

static inline int bit_at(const uint8_t *d, int64_t p) { return (d[p >> 3] >> (7 - (p & 7))) & 1; }

/* one bit inside an arithmetic segment (stuffing rule; 1-bits past the end of the stream, D15.9) */
static inline int seg_bit(const uint8_t *d, int64_t nbits, int64_t *pos, int *zr, int *err) {
    if (*pos >= nbits) { (*pos)++; *zr = 0; return 1; }
    if (*zr >= ZRUN) {
        if (!bit_at(d, *pos)) { *err = 1; return 0; }
        (*pos)++;
        *zr = 0;
        if (*pos >= nbits) { (*pos)++; return 1; }
    }
    int b = bit_at(d, *pos);
    (*pos)++;
    *zr = b ? 0 : *zr + 1;
    return b;
}

static inline int64_t field(const uint8_t *d, int64_t pos, int n) {
    int64_t v = 0;
    for (int i = 0; i < n; i++) v = (v << 1) | bit_at(d, pos + i);
    return v;
}

int64_t mpeg4fa_fba_inter(const uint8_t *data, int64_t nbits, int64_t *state, int64_t eof, int64_t margin,
                          int64_t nlow, int64_t *R, int64_t W, const int64_t *n, const int64_t *pmin,
                          const int64_t *step, int64_t *prev, int64_t max_planes, int64_t *out_vals,
                          int64_t *out_skip, int64_t *out_at) {
    int64_t pos = state[0];
    int64_t k = 0;
    int64_t syms[MAXLOW];
    if (nlow < 1 || nlow > MAXLOW) return 0;
    for (; k < max_planes; k++) {
        if (!eof && nbits - pos < margin) break;
        int64_t a = pos + ((8 - (pos & 7)) & 7);
        if (a + 32 > nbits) break;
        if (data[a >> 3] == 0 && data[(a >> 3) + 1] == 0 && data[(a >> 3) + 2] == 1) break;
        if (pos + 4 > nbits) break;
        if (field(data, pos, 3) != 1) break;            /* is_intra 0, paramset mask 01 */
        int64_t p = pos + 3;
        int64_t skip = 0;
        if (bit_at(data, p++)) {
            for (;;) {
                if (p + 4 > nbits) return k;
                int64_t c = field(data, p, 4);
                p += 4;
                skip += c;
                if (c != 15) break;
            }
        }
        /* the segment */
        int err = 0, zr = 0;
        int64_t low = 0, high = TOP, code = 0;
        for (int i = 0; i < 16; i++) code = (code << 1) | seg_bit(data, nbits, &p, &zr, &err);
        if (err) break;
        for (int64_t j = 0; j < nlow && !err; j++) {
            const int64_t *r = R + j * W;
            int64_t nn = n[j], total = r[nn], rng = high - low + 1;
            int64_t t = ((code - low + 1) * total - 1) / rng;
            if ((code - low + 1) * total - 1 < 0) { err = 2; break; }
            int64_t lo_i = 0, hi_i = nn + 1;              /* kk = number of entries <= t */
            while (lo_i < hi_i) { int64_t mid = (lo_i + hi_i) >> 1; if (r[mid] <= t) lo_i = mid + 1; else hi_i = mid; }
            int64_t kk = lo_i;
            if (kk < 1 || kk > nn) { err = 2; break; }
            syms[j] = kk;
            int64_t hc = r[kk], lc = r[kk - 1];
            high = low + rng * hc / total - 1;
            low = low + rng * lc / total;
            for (;;) {
                if (high < HALF) {
                } else if (low >= HALF) {
                    low -= HALF; high -= HALF; code -= HALF;
                } else if (low >= Q1 && high < Q3) {
                    low -= Q1; high -= Q1; code -= Q1;
                } else break;
                low <<= 1;
                high = (high << 1) | 1;
                code = (code << 1) | seg_bit(data, nbits, &p, &zr, &err);
                if (err) break;
            }
        }
        if (err) break;
        p -= REWIND;
        if (p > nbits) break;
        /* the plane decoded: adapt the models, update the values */
        for (int64_t j = 0; j < nlow; j++) {
            int64_t *r = R + j * W;
            int64_t nn = n[j], kk = syms[j];
            if (r[nn] == MAXF) {
                int64_t acc = 0, last = 0;
                for (int64_t i = 1; i <= nn; i++) {
                    int64_t f = (r[i] - last + 1) / 2;
                    last = r[i];
                    acc += f;
                    r[i] = acc;
                }
            }
            for (int64_t i = kk; i <= nn; i++) r[i] += 1;
            prev[j] += ((nn - kk) + pmin[j]) * step[j];
            out_vals[k * nlow + j] = prev[j];
        }
        out_skip[k] = skip;
        out_at[k] = pos;
        pos = p;
    }
    state[0] = pos;
    return k;
}

/* ---------------------------------------------------------------------------------------------- encoder
 * mpeg4fa_fba_encode codes one segment of adaptive models (rows of R, as above) for the symbols syms[j]
 * (symbol order, 0 = the alphabet's minimum): the bits go to out[0..] as bytes 0/1 with the eager stuffing
 * of D15.9 (a 1 after every 22nd zero), then the flush.  The models adapt as the decoder's do.  Returns the
 * number of bytes written, or -1 when `cap` would be exceeded; zr_out[0] = the trailing zero run.
 */
typedef struct { uint8_t *out; int64_t n, cap; int zr; } wr_t;

static inline int put(wr_t *w, int b) {
    if (w->n + 2 > w->cap) return -1;
    w->out[w->n++] = (uint8_t)b;
    if (b) w->zr = 0;
    else if (++w->zr == ZRUN) { w->out[w->n++] = 1; w->zr = 0; }
    return 0;
}

static inline int follow(wr_t *w, int b, int64_t *opp) {
    if (put(w, b)) return -1;
    for (; *opp > 0; (*opp)--) if (put(w, 1 - b)) return -1;
    return 0;
}

int64_t mpeg4fa_fba_encode(int64_t nlow, int64_t *R, int64_t W, const int64_t *n, const int64_t *syms,
                           uint8_t *out, int64_t cap, int64_t *zr_out) {
    wr_t w = {out, 0, cap, 0};
    int64_t low = 0, high = TOP, opp = 0;
    for (int64_t j = 0; j < nlow; j++) {
        int64_t *r = R + j * W;
        int64_t nn = n[j], s = syms[j], kk = nn - s;
        if (s < 0 || s >= nn) return -1;
        int64_t total = r[nn], rng = high - low + 1, hc = r[kk], lc = r[kk - 1];
        high = low + rng * hc / total - 1;
        low = low + rng * lc / total;
        if (total == MAXF) {
            int64_t acc = 0, last = 0;
            for (int64_t i = 1; i <= nn; i++) { int64_t f = (r[i] - last + 1) / 2; last = r[i]; acc += f; r[i] = acc; }
        }
        for (int64_t i = kk; i <= nn; i++) r[i] += 1;
        for (;;) {
            if (high < HALF) {
                if (follow(&w, 0, &opp)) return -1;
            } else if (low >= HALF) {
                if (follow(&w, 1, &opp)) return -1;
                low -= HALF; high -= HALF;
            } else if (low >= Q1 && high < Q3) {
                opp++; low -= Q1; high -= Q1;
            } else break;
            low <<= 1;
            high = (high << 1) | 1;
        }
    }
    opp++;
    if (follow(&w, low < Q1 ? 0 : 1, &opp)) return -1;
    zr_out[0] = w.zr;
    return w.n;
}
