/* The compiled loops of hump_predictor.physics.kernels: the numpy path's float32 arithmetic
 * (float64 for the coupling-point roll), operation for operation, in one pass over the
 * samples.
 *
 * Built with -O3 -ffp-contract=off -fno-math-errno -fno-trapping-math: no fused multiply-add
 * and no reassociation (the last two only let a loop compute both sides of a select), so every
 * float32 result is the numpy path's bit for bit (the tests check it); sqrtf, fabsf and the
 * comparisons are exact in IEEE arithmetic, and the sample loops vectorise.  Loaded with ctypes:
 * plain C, no Python API.
 *
 * Units as in hump_predictor.physics.dynamics: w = v^2 [m^2/s^2], accelerations [m/s^2],
 * drag [1/m], wind [m/s], steps [m], times [s].
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* hump_predictor.physics.grading: REFINE_PER_SCALE, REFINE_MAX_PIECES,
 * REFINE_BACKWARD_RATIO, REFINE_FROM_REST_LEVEL (passed in, declared once there) */
typedef struct {
    float per_scale;
    float max_pieces;
    float backward_ratio;
    int64_t from_rest_level;
} grading_t;

/* each exported loop also compiled for AVX-512 and AVX2, picked at load time where the CPU
 * has them */
#define CLONES __attribute__((target_clones("avx512f", "avx2", "default")))

static inline float clip0(float x) { return x < 0.0f ? 0.0f : x; } /* NaN stays NaN */

/* a where mask is all ones, b where it is zero, bit for bit: a select the loops vectorise */
static inline float pick(float a, float b, uint32_t mask) {
    uint32_t x, y;
    memcpy(&x, &a, sizeof x);
    memcpy(&y, &b, sizeof y);
    x = (x & mask) | (y & ~mask);
    memcpy(&a, &x, sizeof a);
    return a;
}

static inline float accel(float x, float a, float d, float u) {
    float r = sqrtf(clip0(x)) - u;
    return a - d * r * fabsf(r);
}

static inline float rk4(float w, float a1, float hf, float h2, float h3, float a, float d,
                        float u) {
    float a2 = accel(w + hf * a1, a, d, u);
    float a3 = accel(w + hf * a2, a, d, u);
    float a4 = accel(w + h2 * a3, a, d, u);
    return w + h3 * (a1 + 2.0f * (a2 + a3) + a4);
}

/* dynamics._step_time over a step of h: h2 = float32(2 h), h23 = float32(2 h / 3) as the
 * numpy path rounds them; from w0, v0, a0 to w1, v1, a1 */
static inline float step_time(float h2, float h23, float w0, float w1, float v0, float v1,
                              float a0, float a1) {
    float total_speed = v0 + v1;
    float inv = 1.0f / total_speed;
    float tau = (0.5f * total_speed + v0) * inv;
    tau = tau * 0.5f;
    float dw = w1 - w0;
    float c1 = h2 * a0;
    float c3 = h2 * (a0 + a1) - 2.0f * dw;
    float c2 = dw - c1 - c3;
    float wm = c3 * tau; /* Horner: w0 + tau (c1 + tau (c2 + tau c3)) */
    wm = wm + c2;
    wm = wm * tau;
    wm = wm + c1;
    wm = wm * tau;
    wm = wm + w0;
    wm = wm < 1e-30f ? 1e-30f : wm;
    wm = sqrtf(wm);
    float total = 1.0f / wm;
    total = total + inv;
    return total * h23;
}

/* 2^-k as a float, k in [0, 126]: built from its exponent bits, so the loops vectorise */
static inline float pow2neg(int32_t k) {
    uint32_t bits = (uint32_t)(127 - k) << 23;
    float out;
    memcpy(&out, &bits, sizeof out);
    return out;
}

#define BATCH 256 /* refined samples gathered at a time */

/* dynamics._levels of one sample whose w falls from w0 to w1 in a step: the least L >= 1
 * with 2^L >= clip(ceil(per_scale (w0 - w1) / w1), 2, max_pieces); 2 for a stop (w1 <= 0) */
static inline int32_t level_of(float w0, float w1, const grading_t *g) {
    if (w1 <= 0.0f)
        return 2;
    float need = ceilf(g->per_scale * (w0 - w1) / w1);
    float pieces = need < 2.0f ? 2.0f : (need > g->max_pieces ? g->max_pieces : need);
    int32_t level = 1;
    while ((float)(1 << level) < pieces)
        level++;
    return level;
}

/* backward._refined of the samples idx (count): out[i], the step of hf[i * hstride] back from
 * w[i], redone in the forward engine's pieces reversed (h/2^L, h/2^L, h/2^(L-1), ..., h/2),
 * L = level_of(out[i], w[i]), the finest from rest; w clipped at 0 after each.
 * The samples are gathered in batches and advanced together, each one's pieces its own, so
 * that the loops vectorise; hs = hf 2^-k is the numpy path's float32(h 0.5^k) exactly. */
static void refine(int64_t count, const int64_t *restrict idx, const float *restrict w,
                   float *restrict out, const float *restrict hf, int64_t hstride,
                   const float *restrict a, const float *restrict d, const float *restrict u,
                   const grading_t *g) {
    float x[BATCH], z[BATCH], hs0[BATCH], aa[BATCH], dd[BATCH], uu[BATCH], a1[BATCH];
    int32_t level[BATCH];
    for (int64_t s = 0; s < count; s += BATCH) {
        const int64_t c = count - s < BATCH ? count - s : BATCH;
        int32_t deepest = 0;
        for (int64_t j = 0; j < c; j++) {
            const int64_t i = idx[s + j];
            x[j] = w[i];
            aa[j] = a[i];
            dd[j] = d[i];
            uu[j] = u[i];
            hs0[j] = hf[i * hstride];
            /* the forward engine's level from out[i] to w[i]; the finest from rest */
            level[j] = x[j] > 0.0f ? level_of(out[i], x[j], g) : (int32_t)g->from_rest_level;
            deepest = level[j] > deepest ? level[j] : deepest;
            z[j] = x[j];
            float r = sqrtf(x[j]) - uu[j];
            a1[j] = aa[j] - dd[j] * r * fabsf(r);
        }
        for (int32_t p = 0; p <= deepest; p++) {
            for (int64_t j = 0; j < c; j++) {
                float hs = hs0[j] * pow2neg(level[j] - (p - 1 > 0 ? p - 1 : 0));
                float a_now = p == 0 ? a1[j] : accel(z[j], aa[j], dd[j], uu[j]);
                float zn = clip0(rk4(z[j], a_now, hs, 2.0f * hs, hs / 3.0f, aa[j], dd[j], uu[j]));
                z[j] = p <= level[j] ? zn : z[j];
            }
        }
        for (int64_t j = 0; j < c; j++)
            out[idx[s + j]] = z[j];
    }
}

/* dynamics._sub_steps of the crawling samples idx (count): each crosses the grid step of h from
 * start_m in graded pieces h/2, h/4, ..., h/2^L, h/2^L from w, v, a1, L from its w_rk4
 * (level_of).  Gathered in batches and advanced together, each sample's pieces its own,
 * so that the loops vectorise; hs = float32(h) 2^-e is the numpy path's float32(h 0.5^e)
 * exactly.  Writes w_out (0 where it stopped), v_out, a_out at the end and dt_out (the time
 * taken, until the stop); for a stop, stop [m] (float64, as the numpy path's) and moving = 0.
 * Returns the count of samples that stopped. */
static int64_t sub_steps(int64_t count, const int64_t *restrict idx, const float *restrict w,
                         const float *restrict a1, const float *restrict w_rk4, double h,
                         double start_m, const float *restrict a_s, const float *restrict d,
                         const float *restrict u, uint8_t *restrict moving, double *restrict stop,
                         float *restrict w_out, float *restrict v_out, float *restrict a_out,
                         float *restrict dt_out, const grading_t *g) {
    const float third = 2.0f / 3.0f; /* the numpy path's (2.0 / 3.0) * h, h a float32 array */
    const float hf = (float)h;
    float x[BATCH], vx[BATCH], ax[BATCH], time[BATCH], xn[BATCH], aa[BATCH], dd[BATCH], uu[BATCH];
    int32_t pieces[BATCH];
    int32_t alive[BATCH]; /* int32, as wide as the floats: the selects vectorise */
    int64_t stopped = 0;
    for (int64_t s = 0; s < count; s += BATCH) {
        const int64_t c = count - s < BATCH ? count - s : BATCH;
        int32_t most = 0;
        for (int64_t j = 0; j < c; j++) {
            const int64_t i = idx[s + j];
            x[j] = w[i];
            vx[j] = sqrtf(w[i]); /* as the numpy path: from w, not the step's v */
            ax[j] = a1[i];
            aa[j] = a_s[i];
            dd[j] = d[i];
            uu[j] = u[i];
            time[j] = 0.0f;
            pieces[j] = level_of(w[i], w_rk4[i], g) + 1;
            alive[j] = 1;
            most = pieces[j] > most ? pieces[j] : most;
        }
        for (int32_t k = 0; k < most; k++) {
            for (int64_t j = 0; j < c; j++) {
                const float hs = hf * pow2neg(pieces[j] - 1 > k ? k + 1 : k);
                xn[j] = rk4(x[j], ax[j], hs, 2.0f * hs, hs / 3.0f, aa[j], dd[j], uu[j]);
            }
            for (int64_t j = 0; j < c; j++) { /* a stop within this piece: rare */
                if (alive[j] && k < pieces[j] && xn[j] <= 0.0f) {
                    const float hs = hf * pow2neg(pieces[j] - 1 > k ? k + 1 : k);
                    float frac = x[j] / (x[j] - xn[j]);
                    frac = frac < 0.0f ? 0.0f : (frac > 1.0f ? 1.0f : frac);
                    /* as numpy: the chainage in float64, the piece's share of it in float32 */
                    stop[idx[s + j]] =
                        (start_m + h * (1.0 - ldexp(1.0, -k))) + (double)(frac * hs);
                    alive[j] = 0;
                    x[j] = 0.0f;
                    stopped++;
                }
            }
            for (int64_t j = 0; j < c; j++) {
                const float hs = hf * pow2neg(pieces[j] - 1 > k ? k + 1 : k);
                const float vn = sqrtf(clip0(xn[j]));
                const float r = vn - uu[j];
                const float an = aa[j] - dd[j] * r * fabsf(r);
                const float st =
                    step_time(2.0f * hs, third * hs, x[j], xn[j], vx[j], vn, ax[j], an);
                const uint32_t active = 0u - (uint32_t)(alive[j] & (k < pieces[j]));
                time[j] = pick(time[j] + st, time[j], active);
                x[j] = pick(xn[j], x[j], active);
                vx[j] = pick(vn, vx[j], active);
                ax[j] = pick(an, ax[j], active);
            }
        }
        for (int64_t j = 0; j < c; j++) {
            const int64_t i = idx[s + j];
            w_out[i] = x[j];
            v_out[i] = sqrtf(clip0(x[j]));
            a_out[i] = accel(x[j], aa[j], dd[j], uu[j]);
            dt_out[i] = time[j];
            moving[i] = (uint8_t)alive[j];
        }
    }
    return stopped;
}

/* One grid step of h from start_m for every sample (dynamics.integrate_distance's loop body):
 * w, v, a1 at the start (n,); the stopped samples (moving 0) held at rest.  A cut slowing to a
 * crawl or a stop (per_scale (w - w_rk4) > w_rk4) crosses the step in graded pieces instead.
 * Writes w, v, a1 at the end and the step's time dt; for the samples that stop in it, stop
 * [m] and moving = 0; t_out = t_in + dt where still moving, else t_in [s].  Returns the count
 * of samples that stopped in the step.  x_rk4, idx: room for n. */
static inline int64_t step_all(int64_t n, const float *restrict w, const float *restrict a1,
                               const float *restrict v, double h, double start_m,
                               const float *restrict a_s, const float *restrict d,
                               const float *restrict u, uint8_t *restrict moving,
                               const double *restrict t_in, double *restrict t_out,
                               double *restrict stop, float *restrict w_out, float *restrict v_out,
                               float *restrict a_out, float *restrict dt_out,
                               float *restrict x_rk4, int64_t *restrict idx, const grading_t *g) {
    const float hf = (float)h, h2 = (float)(2.0 * h), h3 = (float)(h / 3.0);
    const float h23 = (float)((2.0 / 3.0) * h);
    for (int64_t i = 0; i < n; i++) { /* every sample in one step: vectorised */
        float x = rk4(w[i], a1[i], hf, h2, h3, a_s[i], d[i], u[i]);
        x_rk4[i] = x;
        float y = pick(x, 0.0f, 0u - (uint32_t)moving[i]); /* 0 where stopped */
        float vn = sqrtf(clip0(y));
        float r = vn - u[i];
        float an = a_s[i] - d[i] * r * fabsf(r);
        w_out[i] = y;
        v_out[i] = vn;
        a_out[i] = an;
        dt_out[i] = step_time(h2, h23, w[i], y, v[i], vn, a1[i], an);
    }
    int64_t count = 0; /* the few that crawl, refined together */
    for (int64_t i = 0; i < n; i++)
        if (moving[i] && g->per_scale * (w[i] - x_rk4[i]) > x_rk4[i])
            idx[count++] = i;
    const int64_t stopped = sub_steps(count, idx, w, a1, x_rk4, h, start_m, a_s, d, u, moving,
                                      stop, w_out, v_out, a_out, dt_out, g);
    for (int64_t i = 0; i < n; i++)
        t_out[i] = moving[i] ? t_in[i] + (double)dt_out[i] : t_in[i];
    return stopped;
}

/* step_all as one call (dynamics.integrate_distance's step for a wind path of its own) */
CLONES int64_t hp_forward_step(int64_t n, const float *restrict w, const float *restrict a1,
                               const float *restrict v, double h, double start_m,
                               const float *restrict a_s, const float *restrict d,
                               const float *restrict u, uint8_t *restrict moving,
                               const double *restrict t_in, double *restrict t_out,
                               double *restrict stop, float *restrict w_out, float *restrict v_out,
                               float *restrict a_out, float *restrict dt_out,
                               float *restrict x_rk4, int64_t *restrict idx, grading_t g) {
    return step_all(n, w, a1, v, h, start_m, a_s, d, u, moving, t_in, t_out, stop, w_out, v_out,
                    a_out, dt_out, x_rk4, idx, &g);
}

/* exponential.exp_nonpositive, operation for operation: exp(x) for x <= 0 (x below
 * EXP_FLOOR taken as EXP_FLOOR), by x = k ln2 + r, |r| <= ln2 / 2, a degree-13 Taylor
 * polynomial of r in Horner form and the exponent bits of 2^k */
#define EXP_FLOOR (-700.0)
#define EXP_BIAS (1023.0 + 4503599627370496.0) /* 1023 + 2^52 */
static inline double exp_nonpositive(double x) {
    const double inv_ln2 = 1.4426950408889634, ln2_hi = 6.93147180369123816490e-01,
                 ln2_lo = 1.90821492927058770002e-10; /* hi: k ln2_hi exact for |k| < 2^20 */
    x = x < EXP_FLOOR ? EXP_FLOOR : x;
    double k = rint(x * inv_ln2);
    double r = x - k * ln2_hi;
    r = r - k * ln2_lo;
    double p = 1.0 / 6227020800.0; /* 1/13! ... 1/0! */
    p = p * r + 1.0 / 479001600.0;
    p = p * r + 1.0 / 39916800.0;
    p = p * r + 1.0 / 3628800.0;
    p = p * r + 1.0 / 362880.0;
    p = p * r + 1.0 / 40320.0;
    p = p * r + 1.0 / 5040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    double biased = k + EXP_BIAS; /* its low mantissa bits hold k + 1023 exactly */
    uint64_t bits;
    memcpy(&bits, &biased, sizeof bits);
    bits = bits << 52; /* k + 1023 into the exponent field: 2^k */
    double scale;
    memcpy(&scale, &bits, sizeof scale);
    return p * scale;
}

/* exponential.exp_nonpositive over n values: the tests hold it to the numpy path's */
CLONES void hp_exp_nonpositive(int64_t n, const double *restrict x, double *restrict out) {
    for (int64_t i = 0; i < n; i++)
        out[i] = exp_nonpositive(x[i]);
}

/* dynamics.integrate_distance's loop over the steps first .. last - 1 (grid nodes, sections),
 * for every sample, in place: w, v, a1 (float32), t [s], moving, stop [m] and, for a wind
 * process (base != NULL), the wind u [m/s], advanced after each step as
 * OrnsteinUhlenbeck.advance (z: the step's standard normals, a row of z_stride per step from
 * the first), a1 then recomputed with it.  A step entering a new section recomputes a1 from
 * its a_rows row (current: the section the state's a1 is of).  After each step but the last,
 * the output columns whose node (col_node, cols of them) it reached are written, one row of
 * out_stride per sample: speed and time (NaN where stopped), and the wind (wind_out, where
 * not NULL).  Returns the count of samples that stopped, -1 where it could not allocate. */
CLONES int64_t hp_forward_run(int64_t n, int64_t first, int64_t last, const double *restrict nodes,
                              const int64_t *restrict section, const float *restrict a_rows,
                              int64_t stride, const float *restrict d, float *restrict u,
                              float *restrict w, float *restrict v, float *restrict a1,
                              uint8_t *restrict moving, double *restrict t, double *restrict stop,
                              int64_t current, const int64_t *restrict col_node, int64_t cols,
                              int64_t out_stride, double *restrict speed_out,
                              double *restrict time_out, double *restrict wind_out,
                              const double *restrict base, const double *restrict z,
                              int64_t z_stride, double sigma, double tau, grading_t g) {
    float *buf = malloc((size_t)n * 5 * sizeof(float)); /* w, v, a1 swapped; dt; x_rk4 */
    double *t2 = malloc((size_t)n * sizeof(double));
    int64_t *idx = malloc((size_t)n * sizeof(int64_t));
    if (buf == NULL || t2 == NULL || idx == NULL) {
        free(buf);
        free(t2);
        free(idx);
        return -1;
    }
    float *wa = w, *va = v, *aa = a1, *wb = buf, *vb = buf + n, *ab = buf + 2 * n;
    float *dt = buf + 3 * n, *x_rk4 = buf + 4 * n;
    double *ta = t, *tb = t2;
    int64_t stopped = 0, col = 0;
    const float *a_sec = a_rows + current * stride;
    for (int64_t j = first; j < last; j++) {
        if (section[j] != current) { /* a new section: the acceleration of its slope */
            current = section[j];
            a_sec = a_rows + current * stride;
            for (int64_t i = 0; i < n; i++) {
                float r = va[i] - u[i];
                aa[i] = a_sec[i] - d[i] * r * fabsf(r);
            }
        }
        stopped += step_all(n, wa, aa, va, nodes[j + 1] - nodes[j], nodes[j], a_sec, d, u, moving,
                            ta, tb, stop, wb, vb, ab, dt, x_rk4, idx, &g);
        float *sw = wa, *sv = va, *sa = aa;
        double *st = ta;
        wa = wb, va = vb, aa = ab, ta = tb;
        wb = sw, vb = sv, ab = sa, tb = st;
        if (base != NULL) { /* the next step's wind, after this step's time; then a1 with it */
            const double *zj = z + (j - first) * z_stride;
            for (int64_t i = 0; i < n; i++) {
                const double step_s = (double)dt[i]; /* read always: the loop vectorises */
                double taken = moving[i] ? step_s : 0.0;
                double decay = exp_nonpositive(-taken / tau);
                double kick = sigma * sqrt(1.0 - decay * decay);
                double wind = base[i] + ((double)u[i] - base[i]) * decay + kick * zj[i];
                u[i] = (float)wind;
                float r = va[i] - u[i];
                aa[i] = a_sec[i] - d[i] * r * fabsf(r);
            }
        }
        if (j + 1 < last) /* the last node's columns are the caller's (its caps) */
            for (; col < cols && col_node[col] == j + 1; col++)
                for (int64_t i = 0; i < n; i++) {
                    const int64_t at = i * out_stride + col;
                    speed_out[at] = moving[i] ? (double)va[i] : NAN;
                    time_out[at] = moving[i] ? ta[i] : NAN;
                    if (wind_out != NULL)
                        wind_out[at] = moving[i] ? (double)u[i] : NAN;
                }
    }
    if (wa != w) { /* the state ended in the work arrays */
        memcpy(w, wa, (size_t)n * sizeof(float));
        memcpy(v, va, (size_t)n * sizeof(float));
        memcpy(a1, aa, (size_t)n * sizeof(float));
        memcpy(t, ta, (size_t)n * sizeof(double));
    }
    free(buf);
    free(t2);
    free(idx);
    return stopped;
}

/* -- shift.shift_last_point's roll over each sample's own offset (float64) -------------- */

static inline double slope64(double w, double a, double d, double u) { /* dw/ds = 2 a(v) */
    double r = sqrt(w < 0.0 ? 0.0 : w) - u;
    double rate = a - d * r * fabs(r);
    return rate * 2.0;
}

/* Each sample rolled from w0 over steps RK4 steps of h [m] (its offset / steps, negative
 * backwards) from stop [m]: sqrt(w) at the end, the running time (2 h / (v0 + v1) a
 * step, at least min_speed in the sum), and for a sample whose w reaches 0 forwards, where
 * (stalled, stalled_at); its time stops there.  As the numpy path, operation for operation,
 * every sample in each step (the loop vectorises).  Returns -1 where it could not allocate. */
CLONES int64_t hp_shift_roll(int64_t n, int64_t steps, double min_speed, const double *restrict w0,
                             const double *restrict h, const double *restrict stop,
                             const double *restrict a, const double *restrict d,
                             const double *restrict u, double *restrict root, double *restrict dt,
                             uint8_t *restrict stalled, double *restrict at) {
    double *w = malloc((size_t)(n > 0 ? n : 1) * sizeof(double));
    if (w == NULL)
        return -1;
    for (int64_t i = 0; i < n; i++) {
        w[i] = w0[i];
        root[i] = sqrt(w0[i]);
        dt[i] = 0.0;
        at[i] = NAN;
        stalled[i] = 0;
    }
    for (int64_t step = 0; step < steps; step++) {
        for (int64_t i = 0; i < n; i++) {
            const double hi = h[i], half = 0.5 * hi, two_h = 2.0 * fabs(hi), x = w[i];
            double k1 = slope64(x, a[i], d[i], u[i]);
            double k2 = slope64(x + half * k1, a[i], d[i], u[i]);
            double k3 = slope64(x + half * k2, a[i], d[i], u[i]);
            double k4 = slope64(x + hi * k3, a[i], d[i], u[i]);
            double w_new = x + hi * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0;
            /* it stops within the step: where w falls to 0 about linearly */
            const int ends = !stalled[i] & (hi > 0.0) & (w_new <= 0.0);
            double gap = x - w_new;
            double share = x / (gap < 1e-12 ? 1e-12 : gap);
            share = share < 0.0 ? 0.0 : (share > 1.0 ? 1.0 : share);
            const double where = stop[i] + hi * ((double)step + share);
            at[i] = ends ? where : at[i];
            stalled[i] = (uint8_t)(stalled[i] | ends);
            w_new = w_new < 0.0 ? 0.0 : w_new;
            double root_new = sqrt(w_new);
            double v_sum = root[i] + root_new;
            v_sum = v_sum < min_speed ? min_speed : v_sum;
            dt[i] = dt[i] + (stalled[i] ? 0.0 : two_h / v_sum);
            w[i] = w_new;
            root[i] = root_new;
        }
    }
    free(w);
    return 0;
}

/* One backward step of every sample from w into out (RK4 and the clip at 0), then the samples
 * that crawl in it (out > ratio w) refined; idx: room for m indices. */
static void step_back(int64_t m, const float *restrict w, float *restrict out, double h,
                      const float *restrict a, const float *restrict d, const float *restrict u,
                      int64_t *restrict idx, const grading_t *g) {
    const float hf = (float)h, h2 = (float)(2.0 * h), h3 = (float)(h / 3.0);
    for (int64_t i = 0; i < m; i++) {
        float x = w[i];
        float r = sqrtf(x) - u[i];
        float a1 = a[i] - d[i] * r * fabsf(r);
        out[i] = clip0(rk4(x, a1, hf, h2, h3, a[i], d[i], u[i]));
    }
    int64_t count = 0;
    for (int64_t i = 0; i < m; i++)
        if (out[i] > g->backward_ratio * w[i])
            idx[count++] = i;
    refine(count, idx, w, out, &hf, 0, a, d, u, g);
}

/* backward.integrate_backward's loop: from the last node back to the first.  w (m,) is
 * integrated in place; a_rows (sections, m) and winds (wind columns, m), each row stride
 * entries after the one before (the m samples may be a share of a row). */
CLONES int64_t hp_backward(int64_t m, float *restrict w, int64_t intervals,
                           const double *restrict nodes, const int64_t *restrict section,
                           const float *restrict a_rows, int64_t stride, const float *restrict d,
                           const float *restrict winds, const int64_t *restrict wind_col,
                           grading_t g) {
    float *tmp = malloc((size_t)m * sizeof(float));
    int64_t *idx = malloc((size_t)m * sizeof(int64_t));
    if (tmp == NULL || idx == NULL) {
        free(tmp);
        free(idx);
        return -1;
    }
    for (int64_t j = intervals - 1; j >= 0; j--) {
        double h = nodes[j] - nodes[j + 1];
        step_back(m, w, tmp, h, a_rows + section[j] * stride, d, winds + wind_col[j] * stride, idx,
                  &g);
        memcpy(w, tmp, (size_t)m * sizeof(float));
    }
    free(tmp);
    free(idx);
    return 0;
}

/* backward._integrate_to_own_ends's loop: sample i joins at the interval holding own_end[i];
 * in an interval where any sample's end lies (starting_any), every joined sample crosses it in
 * the pieces shares (k,) of its own part, else in one step.  a_rows as in hp_backward, of
 * sections rows.  The samples are first ordered by the interval they join at, the latest
 * first (a counting sort), so that each interval runs over the joined ones only: a prefix. */
CLONES int64_t hp_backward_own_ends(int64_t m, float *restrict w, int64_t intervals,
                                    const double *restrict nodes, const int64_t *restrict section,
                                    const float *restrict a_rows, int64_t stride, int64_t sections,
                                    const float *restrict d, const float *restrict u,
                                    const double *restrict own_end,
                                    const uint8_t *restrict starting_any, int64_t k,
                                    const float *restrict shares, grading_t g) {
    float *work = malloc((size_t)m * 6 * sizeof(float));
    double *ends = malloc((size_t)m * sizeof(double));
    int64_t *idx = malloc((size_t)m * sizeof(int64_t));
    int64_t *order = malloc((size_t)m * sizeof(int64_t));
    int64_t *join = malloc((size_t)(m + intervals + 1) * sizeof(int64_t));
    float **rows = calloc((size_t)sections, sizeof(float *)); /* each used row, reordered */
    if (work == NULL || ends == NULL || idx == NULL || order == NULL || join == NULL ||
        rows == NULL) {
        free(work), free(ends), free(idx), free(order), free(join), free(rows);
        return -1;
    }
    float *wp = work, *dp = work + m, *up = work + 2 * m, *hi = work + 3 * m;
    float *dh = work + 4 * m, *tmp = work + 5 * m;
    int64_t *place = join + m; /* where each interval's joiners start in the order */
    for (int64_t j = 0; j <= intervals; j++)
        place[j] = 0;
    for (int64_t i = 0; i < m; i++) { /* the interval holding the end: nodes[j] < end */
        int64_t j = intervals - 1;
        while (j > 0 && nodes[j] >= own_end[i])
            j--;
        join[i] = j;
        place[j]++;
    }
    int64_t next = 0; /* a counting sort: the latest interval's joiners first */
    for (int64_t j = intervals - 1; j >= 0; j--) {
        const int64_t size = place[j];
        place[j] = next;
        next += size;
    }
    for (int64_t i = 0; i < m; i++)
        order[place[join[i]]++] = i;
    for (int64_t i = 0; i < m; i++) {
        const int64_t o = order[i];
        wp[i] = w[o], dp[i] = d[o], up[i] = u[o], ends[i] = own_end[o];
    }
    int64_t status = 0, mj = 0;
    for (int64_t j = intervals - 1; j >= 0; j--) {
        while (mj < m && ends[mj] > nodes[j]) /* the joined prefix grows going back */
            mj++;
        double left = nodes[j], right = nodes[j + 1];
        const int64_t sec = section[j];
        if (rows[sec] == NULL) { /* this section's accelerations, reordered once */
            rows[sec] = malloc((size_t)m * sizeof(float));
            if (rows[sec] == NULL) {
                status = -1;
                break;
            }
            const float *row = a_rows + sec * stride;
            for (int64_t i = 0; i < m; i++)
                rows[sec][i] = row[order[i]];
        }
        const float *a = rows[sec];
        int64_t pieces = starting_any[j] ? k : 1;
        for (int64_t i = 0; i < mj; i++) {
            double end = ends[i] < right ? ends[i] : right;
            hi[i] = (float)(left - end);
        }
        for (int64_t p = 0; p < pieces; p++) {
            const float share = starting_any[j] ? shares[p] : 1.0f; /* the numpy path's h * 1 */
            for (int64_t i = 0; i < mj; i++) {
                dh[i] = hi[i] * share;
                float x = wp[i];
                float r = sqrtf(x) - up[i];
                float a1 = a[i] - dp[i] * r * fabsf(r);
                tmp[i] = clip0(rk4(x, a1, dh[i], 2.0f * dh[i], dh[i] / 3.0f, a[i], dp[i], up[i]));
            }
            int64_t count = 0; /* the joined samples that crawl, redone */
            for (int64_t i = 0; i < mj; i++)
                if (tmp[i] > g.backward_ratio * wp[i])
                    idx[count++] = i;
            refine(count, idx, wp, tmp, dh, 1, a, dp, up, &g);
            for (int64_t i = 0; i < mj; i++)
                wp[i] = tmp[i];
        }
    }
    for (int64_t i = 0; i < m; i++)
        w[order[i]] = wp[i];
    for (int64_t s = 0; s < sections; s++)
        free(rows[s]);
    free(work), free(ends), free(idx), free(order), free(join), free(rows);
    return status;
}

/* -- order statistics: the values a sort puts at given positions (NaN last) ------------ */

#define DIGIT_BITS 11
#define DIGITS (1 << DIGIT_BITS)
#define SMALL 48 /* a bucket this small is sorted outright */
#define NAN_KEY UINT64_MAX

/* an unsigned key in the values' order: the sign bit flipped for numbers >= 0, every bit for
 * negative ones (so -0 sorts just before +0); every NaN the largest key */
static inline uint64_t key64(double x) {
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    if (x != x)
        return NAN_KEY;
    return (u >> 63) ? ~u : (u | 0x8000000000000000ull);
}

static inline double value64(uint64_t k) {
    if (k == NAN_KEY)
        return NAN;
    uint64_t u = (k >> 63) ? (k & 0x7fffffffffffffffull) : ~k;
    double x;
    memcpy(&x, &u, sizeof x);
    return x;
}

/* float32 keys in the top half of a uint64 (the bottom half 0), the same order */
static inline uint64_t key32(float x) {
    uint32_t u;
    memcpy(&u, &x, sizeof u);
    if (x != x)
        return NAN_KEY;
    u = (u >> 31) ? ~u : (u | 0x80000000u);
    return (uint64_t)u << 32;
}

static inline float value32(uint64_t k) {
    if (k == NAN_KEY)
        return NAN;
    uint32_t u = (uint32_t)(k >> 32);
    u = (u >> 31) ? (u & 0x7fffffffu) : ~u;
    float x;
    memcpy(&x, &u, sizeof x);
    return x;
}

/* out[j] = the key at ascending position ranks[j] of keys[0 .. n) (ranks ascending, < n),
 * most significant digit first: a histogram of the digit at shift, then only the buckets
 * holding a rank, each on to the next digit; work: room for 6 n keys */
static void select_keys(const uint64_t *keys, int64_t n, const int64_t *ranks, int64_t m,
                        uint64_t *out, int shift, uint64_t *work) {
    if (n <= SMALL || shift < 0) { /* sorted outright (or every key equal) */
        uint64_t small[SMALL];
        if (n > SMALL) { /* every key equal: no digit left */
            for (int64_t j = 0; j < m; j++)
                out[j] = keys[0];
            return;
        }
        for (int64_t i = 0; i < n; i++) {
            uint64_t x = keys[i];
            int64_t p = i;
            while (p > 0 && small[p - 1] > x) {
                small[p] = small[p - 1];
                p--;
            }
            small[p] = x;
        }
        for (int64_t j = 0; j < m; j++)
            out[j] = small[ranks[j]];
        return;
    }
    int64_t count[DIGITS];
    memset(count, 0, sizeof count);
    for (int64_t i = 0; i < n; i++)
        count[(keys[i] >> shift) & (DIGITS - 1)]++;
    const int next = shift >= DIGIT_BITS ? shift - DIGIT_BITS : (shift > 0 ? 0 : -1);
    int64_t below = 0, bin = 0, j = 0;
    while (j < m) {
        while (below + count[bin] <= ranks[j]) /* the bin holding position ranks[j] */
            below += count[bin++];
        int64_t group = 0, rel[64];
        while (j + group < m && ranks[j + group] < below + count[bin] && group < 64) {
            rel[group] = ranks[j + group] - below;
            group++;
        }
        if (count[bin] == n) { /* every key in this bin: the next digit, no copy */
            select_keys(keys, n, rel, group, out + j, next, work);
        } else {
            int64_t size = 0;
            for (int64_t i = 0; i < n; i++) {
                const uint64_t x = keys[i];
                work[size] = x;
                size += (int64_t)(((x >> shift) & (DIGITS - 1)) == (uint64_t)bin);
            }
            select_keys(work, size, rel, group, out + j, next, work + size);
        }
        j += group;
    }
}

/* Row r of rows (count of them, n float32 entries each, the next row stride entries on)
 * gives out[r m + j] = its entry at ascending position ranks[r m + j] (NaN last, ranks of a
 * row ascending and < n).  Returns -1 where it could not allocate, else 0. */
int64_t hp_select_rows_f32(int64_t count, int64_t n, const float *restrict rows, int64_t stride,
                           const int64_t *restrict ranks, int64_t m, float *restrict out) {
    uint64_t *keys = malloc((size_t)n * 7 * sizeof(uint64_t) + 64);
    uint64_t *found = malloc((size_t)(m > 0 ? m : 1) * sizeof(uint64_t));
    if (keys == NULL || found == NULL) {
        free(keys);
        free(found);
        return -1;
    }
    for (int64_t r = 0; r < count; r++) {
        const float *row = rows + r * stride;
        for (int64_t i = 0; i < n; i++)
            keys[i] = key32(row[i]);
        select_keys(keys, n, ranks + r * m, m, found, 64 - DIGIT_BITS, keys + n);
        for (int64_t j = 0; j < m; j++)
            out[r * m + j] = value32(found[j]);
    }
    free(keys);
    free(found);
    return 0;
}

/* values (n float64) at the ascending positions ranks (m, ascending, < n) into out, NaN
 * last.  Returns -1 where it could not allocate, else 0. */
int64_t hp_select_f64(int64_t n, const double *restrict values, const int64_t *restrict ranks,
                      int64_t m, double *restrict out) {
    uint64_t *keys = malloc((size_t)n * 7 * sizeof(uint64_t) + 64);
    uint64_t *found = malloc((size_t)(m > 0 ? m : 1) * sizeof(uint64_t));
    if (keys == NULL || found == NULL) {
        free(keys);
        free(found);
        return -1;
    }
    for (int64_t i = 0; i < n; i++)
        keys[i] = key64(values[i]);
    select_keys(keys, n, ranks, m, found, 64 - DIGIT_BITS, keys + n);
    for (int64_t j = 0; j < m; j++)
        out[j] = value64(found[j]);
    free(keys);
    free(found);
    return 0;
}
