/* triswerve tracker step in float32: the body model of triswerve.control.mpc.LtvMpc
 * (reference linearisation, total increments, twists in the reference frame), its
 * horizon policy, limit rows, guard and module logic.  Each block names the Python it
 * mirrors.  No allocation: DAQP takes its memory from a static arena (tsw_arena.c).
 */
#include <math.h>
#include <string.h>

#include "api.h"
#include "tsw_arena.h"
#include "tsw_step.h"

#define TWO_PI 6.28318530717958647692f
#define PI_F 3.14159265358979323846f
#define HALF_PI 1.57079632679489661923f
#define INF_F 1e30f
#define TSW_EPS_PROX 1e-6f

/* Phase probes for the emulator's profile (the harness defines tsw_probe). */
#ifdef TSW_PROFILE
void tsw_probe(int phase);
#define PROBE(i) tsw_probe(i)
#else
#define PROBE(i) ((void)0)
#endif

typedef char tsw_float_solver_check[sizeof(c_float) == sizeof(float) ? 1 : -1];

static float clampf(float v, float lo, float hi) { return v < lo ? lo : (v > hi ? hi : v); }

/* geometry.turn_xy: (x, y) turned by angle. */
static void turn_xy(const float u[3], float angle, float out[3]) {
    float c = cosf(angle), s = sinf(angle);
    float x = u[0], y = u[1];
    out[0] = c * x - s * y;
    out[1] = s * x + c * y;
    out[2] = u[2];
}

/* horizon.CurvatureHorizon / FixedHorizon: Np from max |kappa| over the look-ahead, by
 * the law's thresholds (tabulated exactly in double by the generator). */
static void horizon(const tsw_window *win, int32_t *np, int32_t *nc) {
    float kap = 0.0f;
    int i, n = TSW_NP_MIN;
    for (i = 0; i < TSW_LOOKAHEAD; i++) {
        float a = fabsf(win->kappa[i]);
        if (a > kap) kap = a;
    }
    for (i = 0; i < TSW_NP_MAX - TSW_NP_MIN; i++)
        if (kap >= tsw_kappa_thresh[i]) n = TSW_NP_MIN + i + 1;
    *np = n;
    *nc = (TSW_NC_CAP > 0 && TSW_NC_CAP < n) ? TSW_NC_CAP : n;
}

/* The state of a fresh run from tsw_reset's arguments (kept in ws->start); the warm
 * start multipliers and the arena's peak are left as they are. */
static void start_state(tsw_workspace *ws) {
    const float *ref_state0 = ws->start, *ref_control0 = ws->start + 3;
    const float *pose0 = ws->start + 6, *twist0 = ws->start + 9;
    const float *angles0 = ws->start + 12, *speeds0 = ws->start + 12 + TSW_N_MODULES;
    int i;
    for (i = 0; i < 3; i++) {
        ws->u_body[i] = twist0[i];
        ws->ur_prev[i] = ref_control0[i];
    }
    for (i = 0; i < TSW_N_MODULES; i++) {
        ws->angles[i] = angles0[i];
        ws->cmd_speeds[i] = speeds0[i];
    }
    ws->thr_prev = ref_state0[2];
    ws->he = isfinite(pose0[2]) ? remainderf(pose0[2] - ws->thr_prev, TWO_PI) : 0.0f;
    turn_xy(ws->u_body, ws->he, ws->u_prev);
    memset(ws->plan, 0, sizeof(ws->plan));
    memset(ws->plan_du, 0, sizeof(ws->plan_du));
    ws->plan_len = 0;
    ws->plan_nc = 0;
    ws->plan_k = -1;
    ws->started = 0;
}

void tsw_reset(tsw_workspace *ws, const float ref_state0[3], const float ref_control0[3],
               const float pose0[3], const float twist0[3],
               const float angles0[TSW_N_MODULES], const float speeds0[TSW_N_MODULES]) {
    int i;
    memset(ws, 0, sizeof(*ws));
    for (i = 0; i < 3; i++) {
        ws->start[i] = ref_state0[i];
        ws->start[3 + i] = ref_control0[i];
        ws->start[6 + i] = pose0[i];
        ws->start[9 + i] = twist0 ? twist0[i] : 0.0f;
    }
    for (i = 0; i < TSW_N_MODULES; i++) {
        ws->start[12 + i] = angles0 ? angles0[i] : 0.0f;
        ws->start[12 + TSW_N_MODULES + i] = speeds0 ? speeds0[i] : 0.0f;
    }
    start_state(ws);
}

void tsw_warm_up(tsw_workspace *ws, int32_t k, const tsw_window *win, const float pose[3]) {
    tsw_output out;
    tsw_step(ws, k, win, pose, &out);
    start_state(ws);
}

/* condensing.predict_window + LtvMpc._cost (body model, twists in the reference frame):
 * H = Θᵀ2QΘ + 2R + S terms, g = 2ΘᵀQΨξ + S term, for Np, Nc. */
static void cost(tsw_workspace *ws, const tsw_window *win, int np, int nc,
                 const float xe0[3], const float ue_prev[3]) {
    const float T = TSW_DT;
    const int nu = 3 * nc;
    float cl[TSW_NP_MAX][2];
    float e[TSW_NP_MAX][3][3];
    float acc[3][3];
    int l, i, j, r, a, b;
    float c0 = 0.0f, c1 = 0.0f;
    for (l = 0; l < np; l++) {
        float th = win->states[l][2], vx = win->controls[l][0], vy = win->controls[l][1];
        float c = cosf(th), s = sinf(th);
        c0 += T * (-vx * s - vy * c);
        c1 += T * (vx * c - vy * s);
        cl[l][0] = c0;  /* c_{l+1} */
        cl[l][1] = c1;
        /* E_l = B~_l - rows_xy[c_{l+1} ⊗ b2_l], B~ = T R(theta), b2 = (0, 0, T) */
        e[l][0][0] = T * c; e[l][0][1] = -T * s; e[l][0][2] = -c0 * T;
        e[l][1][0] = T * s; e[l][1][1] = T * c;  e[l][1][2] = -c1 * T;
        e[l][2][0] = 0.0f;  e[l][2][1] = 0.0f;   e[l][2][2] = T;
    }
    for (i = 0; i < nc; i++) {
        memset(acc, 0, sizeof(acc));
        for (j = 0; j < np; j++) {
            if (j >= i)
                for (r = 0; r < 3; r++)
                    for (a = 0; a < 3; a++) acc[r][a] += e[j][r][a];
            for (r = 0; r < 3; r++)
                for (a = 0; a < 3; a++) ws->aug[3 * j + r][3 * i + a] = acc[r][a];
        }
    }
    for (j = 0; j < np; j++) {
        for (r = 0; r < 3; r++) {
            float *rr = ws->aug[3 * j + r];
            /* free response: S(j, 0) u_e(-1) + x_e(0) with the heading error left out */
            rr[nu] = rr[0] * ue_prev[0] + rr[1] * ue_prev[1] + rr[2] * ue_prev[2]
                     + (r < 2 ? xe0[r] : 0.0f);
        }
        for (r = 0; r < 2; r++) {
            float *rr = ws->aug[3 * j + r], *rt = ws->aug[3 * j + 2];
            for (a = 0; a <= nu; a++) rr[a] += cl[j][r] * rt[a];
        }
        ws->aug[3 * j + 2][nu] += xe0[2];  /* aug[2::3, nu] += xe0[2] */
    }
    /* full = augᵀ 2Q aug */
    for (a = 0; a < nu; a++) {
        for (b = a; b <= nu; b++) {
            float sum = 0.0f;
            /* Θ(j, i) = 0 for i > j: the rows before the later block add nothing */
            int j0 = (b < nu && b / 3 > a / 3) ? b / 3 : a / 3;
            for (j = j0; j < np; j++)
                for (r = 0; r < 3; r++)
                    sum += 2.0f * tsw_q[r] * ws->aug[3 * j + r][a] * ws->aug[3 * j + r][b];
            if (b < nu) {
                ws->H[a * nu + b] = sum;
                ws->H[b * nu + a] = sum;
            } else {
                ws->g[a] = sum;
            }
        }
    }
    /* QpShape.h_const and s_gmat */
    for (a = 0; a < nu; a++) {
        int ba = a / 3, ca = a % 3;
        ws->H[a * nu + a] += 2.0f * tsw_r[ca];
        for (b = 0; b < nu; b++) {
            int bb = b / 3, cb = b % 3;
            if (ca == cb) {
                int mx = ba > bb ? ba : bb;
                ws->H[a * nu + b] += 2.0f * (float)(np - mx) * tsw_s[ca];
            }
        }
        ws->g[a] += 2.0f * (float)(np - ba) * tsw_s[ca] * ue_prev[ca];
    }
}

/* LtvMpc._bounds with BodyModel.limit_rows (BodyLimitRows.build and the heading-recovery
 * rows): the ΔU box (total increments, world-frame translation) and the limit rows of the
 * first min(Nc, 5) steps.
 * Returns the number of rows. */
static int bounds(tsw_workspace *ws, const tsw_window *win, int nc, const float ue_prev[3],
                  const float ubar_prev[TSW_NC_MAX][3], float eth) {
    const int nu = 3 * nc;
    const int nr = nc < TSW_ROW_STEPS ? nc : TSW_ROW_STEPS;
    float base[TSW_NC_MAX][3], prev[TSW_NC_MAX][3];
    float av[TSW_N_MODULES][3], bv[TSW_N_MODULES][3], wheel_prev[3];
    float hec = cosf(ws->he), hes = sinf(ws->he);
    float *A = ws->A, *lo = ws->hard_lo + nu, *hi = ws->hard_hi + nu;
    int j, l, c, i, row = 0;
    for (j = 0; j < nc; j++)
        for (c = 0; c < 3; c++) base[j][c] = win->controls[j][c] + ue_prev[c];
    /* box: -bound - shift <= Δu(j) <= bound - shift */
    for (j = 0; j < nc; j++) {
        const float *p = j == 0 ? ws->u_prev : base[j - 1];
        const float *urp = j == 0 ? ws->ur_prev : win->controls[j - 1];
        float ct = cosf(ws->turns[j]), st = sinf(ws->turns[j]);
        float sh[3];
        for (c = 0; c < 3; c++) sh[c] = win->controls[j][c] - urp[c];
        sh[0] += p[0] - (ct * p[0] + st * p[1]);
        sh[1] += p[1] - (-st * p[0] + ct * p[1]);
        for (c = 0; c < 3; c++) {
            ws->hard_lo[3 * j + c] = -tsw_bound[c] - sh[c];
            ws->hard_hi[3 * j + c] = tsw_bound[c] - sh[c];
        }
    }
    /* the operating point's u(j-1): prev[0] = u_prev, then the shifted plan */
    for (c = 0; c < 3; c++) prev[0][c] = ws->u_prev[c];
    for (j = 1; j < nc; j++)
        for (c = 0; c < 3; c++) prev[j][c] = ubar_prev[j - 1][c];
    turn_xy(ws->u_body, ws->he, wheel_prev);  /* LtvMpc._wheel_prev */
    for (i = 0; i < TSW_N_MODULES; i++) {
        float ca = cosf(ws->angles[i]), sa = sinf(ws->angles[i]);
        float cr = ca * hec - sa * hes, sr = ca * hes + sa * hec;
        av[i][0] = cr; av[i][1] = sr; av[i][2] = sa * tsw_px[i] - ca * tsw_py[i];
        bv[i][0] = -sr; bv[i][1] = cr; bv[i][2] = ca * tsw_px[i] + sa * tsw_py[i];
    }
    memset(A, 0, sizeof(float) * (size_t)TSW_NROWS_MAX * (size_t)nu);
#define ROWP(r) (A + (size_t)(r) * (size_t)nu)
    /* body speed 16-gon on u(j) */
    for (j = 0; j < nr; j++)
        for (i = 0; i < TSW_NPOLY; i++, row++) {
            float off = tsw_poly[i][0] * base[j][0] + tsw_poly[i][1] * base[j][1];
            for (l = 0; l <= j; l++) { ROWP(row)[3 * l] = tsw_poly[i][0]; ROWP(row)[3 * l + 1] = tsw_poly[i][1]; }
            lo[row] = -TSW_VCAP - off; hi[row] = TSW_VCAP - off;
        }
    /* yaw rate */
    for (j = 0; j < nr; j++, row++) {
        for (l = 0; l <= j; l++) ROWP(row)[3 * l + 2] = 1.0f;
        lo[row] = -TSW_YAW_RATE - base[j][2]; hi[row] = TSW_YAW_RATE - base[j][2];
    }
    /* wheel speed along each wheel's direction */
    for (j = 0; j < nr; j++)
        for (i = 0; i < TSW_N_MODULES; i++, row++) {
            float off = av[i][0] * base[j][0] + av[i][1] * base[j][1] + av[i][2] * base[j][2];
            float cap = j == 0 ? TSW_WHEEL_SPEED * TSW_COS_SRT : TSW_WHEEL_SPEED;
            for (l = 0; l <= j; l++) for (c = 0; c < 3; c++) ROWP(row)[3 * l + c] = av[i][c];
            lo[row] = -cap - off; hi[row] = cap - off;
        }
    /* steering rate: the normal component, slab widening with j */
    for (j = 0; j < nr; j++)
        for (i = 0; i < TSW_N_MODULES; i++, row++) {
            const float *wp = j == 0 ? wheel_prev : prev[j];
            float off = bv[i][0] * base[j][0] + bv[i][1] * base[j][1] + bv[i][2] * base[j][2];
            float vp = fabsf(av[i][0] * wp[0] + av[i][1] * wp[1] + av[i][2] * wp[2]);
            float cap = (vp + (float)(j + 1) * TSW_AWT) * tsw_sin_steps[j];
            for (l = 0; l <= j; l++) for (c = 0; c < 3; c++) ROWP(row)[3 * l + c] = bv[i][c];
            lo[row] = -cap - off; hi[row] = cap - off;
        }
    /* wheel acceleration: the change along the direction */
    for (j = 0; j < nr; j++)
        for (i = 0; i < TSW_N_MODULES; i++, row++) {
            const float *bp = j == 0 ? wheel_prev : base[j - 1];
            float off = 0.0f;
            for (c = 0; c < 3; c++) { off += av[i][c] * (base[j][c] - bp[c]); ROWP(row)[3 * j + c] = av[i][c]; }
            lo[row] = -TSW_AWT - off; hi[row] = TSW_AWT - off;
        }
    /* body acceleration 16-gon on v(j) - Rot_j v(j-1) */
    for (j = 0; j < nr; j++) {
        float rc = cosf(ws->turns[j]), rs = sinf(ws->turns[j]);
        const float *bp = j == 0 ? prev[0] : base[j - 1];
        for (i = 0; i < TSW_NPOLY; i++, row++) {
            float p0 = tsw_poly[i][0], p1 = tsw_poly[i][1];
            float q0 = p0 * rc - p1 * rs, q1 = p0 * rs + p1 * rc;
            float off = p0 * base[j][0] + p1 * base[j][1] - (q0 * bp[0] + q1 * bp[1]);
            for (l = 0; l < j; l++) { ROWP(row)[3 * l] = p0 - q0; ROWP(row)[3 * l + 1] = p1 - q1; }
            ROWP(row)[3 * j] = p0; ROWP(row)[3 * j + 1] = p1;
            lo[row] = -TSW_ACAP - off; hi[row] = TSW_ACAP - off;
        }
    }
    /* heading recovery (LtvMpc._yaw_band) */
    if (fabsf(eth) > TSW_RECOVERY_RAD) {
        float w0 = sqrtf(2.0f * TSW_RECOVERY_ACC * fabsf(eth));
        for (j = 0; j < nr; j++, row++) {
            float w = w0 + TSW_RECOVERY_ACC * TSW_DT * (float)(j + 1);
            float off = base[j][2];
            for (l = 0; l <= j; l++) ROWP(row)[3 * l + 2] = 1.0f;
            lo[row] = win->controls[j][2] - w - off; hi[row] = win->controls[j][2] + w - off;
        }
    }
#undef ROWP
    return row;
}

/* One DAQP solve, its memory from the arena; warm is the slot of the multipliers to
 * start from (NULL: cold).  Returns DAQP's exit flag. */
static int solve_once(tsw_workspace *ws, int n, int nrow, float *H, float *f, float *A,
                      float *lo, float *hi, int warm, float eps_prox, int32_t *iters) {
    DAQPProblem qp;
    DAQPResult res;
    DAQPSettings settings;
    int i, m = n + nrow;
    memset(&qp, 0, sizeof(qp));
    memset(&res, 0, sizeof(res));
    for (i = 0; i < m; i++) ws->sense[i] = 0;
    if (warm >= 0) {
        /* daqp_dual_init_active: the previous multipliers' signs give the active set */
        for (i = 0; i < ws->warm[warm].count; i++) {
            float v = ws->warm[warm].val[i];
            ws->sense[ws->warm[warm].idx[i]] = v > 0.0f ? DAQP_ACTIVE : DAQP_ACTIVE + DAQP_LOWER;
        }
    }
    qp.n = n; qp.m = m; qp.ms = n;
    qp.H = H; qp.f = f; qp.A = A; qp.bupper = hi; qp.blower = lo; qp.sense = ws->sense;
    daqp_default_settings(&settings);
    if (eps_prox > 0.0f) settings.eps_prox = eps_prox;
    res.x = ws->x;
    res.lam = ws->lam;
    tsw_arena_reset();
    ws->solves++;
    daqp_quadprog(&res, &qp, &settings);
    if (tsw_arena_failed()) res.exitflag = DAQP_EXIT_UNSUPPORTED;
    if ((int32_t)tsw_arena_peak() > ws->arena_peak) ws->arena_peak = (int32_t)tsw_arena_peak();
    *iters = res.iter;
    for (i = 0; i < n && res.exitflag >= 0; i++)
        if (!isfinite(ws->x[i])) res.exitflag = DAQP_EXIT_UNSUPPORTED;
    return res.exitflag;
}

/* qp.DaqpSolver.solve: warm from the last multipliers of the same shape, a failed warm
 * solve retried cold; the multipliers kept on success, forgotten on failure.  feasible:
 * the QP is known feasible (the softened one), so a failure is float round-off: then one
 * more cold solve with DAQP's proximal-point iterations (the same optimum; in float32
 * they solve softened QPs whose plain solve stops as "infeasible"). */
static int solve(tsw_workspace *ws, int n, int nrow, float *H, float *f, float *A,
                 float *lo, float *hi, int feasible, int32_t *iters) {
    int i, slot = -1, flag = -2, m = n + nrow, count = 0;
    if (m > TSW_NZ_MAX + TSW_NROWS_SOFT) return DAQP_EXIT_UNSUPPORTED;
    for (i = 0; i < TSW_WARM_SLOTS; i++)
        if (ws->warm[i].n == n && ws->warm[i].m == m) slot = i;
    if (slot >= 0) flag = solve_once(ws, n, nrow, H, f, A, lo, hi, slot, 0.0f, iters);
    if (flag < 0) flag = solve_once(ws, n, nrow, H, f, A, lo, hi, -1, 0.0f, iters);
    if (flag < 0 && feasible)
        flag = solve_once(ws, n, nrow, H, f, A, lo, hi, -1, TSW_EPS_PROX, iters);
    if (flag < 0) {
        if (slot >= 0) ws->warm[slot].n = 0;
        return flag;
    }
    if (slot < 0) {
        slot = ws->warm_next;
        ws->warm_next = (ws->warm_next + 1) % TSW_WARM_SLOTS;
    }
    for (i = 0; i < m; i++) {
        if (ws->lam[i] > 1e-12f || ws->lam[i] < -1e-12f) {
            if (count == TSW_NZ_MAX) { count = -1; break; }
            ws->warm[slot].idx[count] = (int16_t)i;
            ws->warm[slot].val[count++] = ws->lam[i];
        }
    }
    ws->warm[slot].n = count < 0 ? 0 : n;  /* more than n multipliers: no warm start */
    ws->warm[slot].m = m;
    ws->warm[slot].count = count;
    return flag;
}

/* LtvMpc._soft_qp: z = [ΔU; σ], every limit row softened by ε = slack_scale σ. */
static int solve_soft(tsw_workspace *ws, int nu, int nt, int32_t *iters) {
    const int nz = nu + 1;
    int i, j;
    float *Hs = ws->H, *A = ws->A, *lo = ws->lo, *hi = ws->hi;
    /* H (nu x nu, packed in ws->H) grows to nz x nz: move rows from the end */
    for (i = nu - 1; i >= 0; i--) {
        for (j = nu - 1; j >= 0; j--) Hs[i * nz + j] = Hs[i * nu + j];
    }
    for (i = 0; i < nu; i++) { Hs[i * nz + nu] = 0.0f; Hs[nu * nz + i] = 0.0f; }
    Hs[nu * nz + nu] = 2.0f;
    ws->g[nu] = 1.0f;
    /* A (nt x nu, the hard rows) grows in place into [A, -s; A, +s] (2nt x nz): the
     * second half lies past every hard row, the first half is written backwards */
    for (i = nt - 1; i >= 0; i--) {
        for (j = 0; j < nu; j++)
            A[(size_t)(nt + i) * (size_t)nz + (size_t)j] = A[(size_t)i * (size_t)nu + (size_t)j];
        A[(size_t)(nt + i) * (size_t)nz + (size_t)nu] = TSW_SLACK_SCALE;
    }
    for (i = nt - 1; i >= 0; i--) {
        for (j = nu - 1; j >= 0; j--)
            A[(size_t)i * (size_t)nz + (size_t)j] = A[(size_t)i * (size_t)nu + (size_t)j];
        A[(size_t)i * (size_t)nz + (size_t)nu] = -TSW_SLACK_SCALE;
    }
    for (i = 0; i < nu; i++) { lo[i] = ws->hard_lo[i]; hi[i] = ws->hard_hi[i]; }
    lo[nu] = 0.0f; hi[nu] = INF_F;
    for (i = 0; i < nt; i++) {
        lo[nz + i] = -INF_F; hi[nz + i] = ws->hard_hi[nu + i];
        lo[nz + nt + i] = ws->hard_lo[nu + i]; hi[nz + nt + i] = INF_F;
    }
    return solve(ws, nz, 2 * nt, Hs, ws->g, A, lo, hi, 1, iters);
}

/* LtvMpc._stop (body model, reference frame). */
static void stop(const tsw_workspace *ws, float u[3]) {
    float speed;
    turn_xy(ws->u_prev, -ws->turns[0], u);
    speed = sqrtf(u[0] * u[0] + u[1] * u[1]);
    if (speed > 0.0f) {
        float f = 1.0f - tsw_bound[0] / speed;
        if (f < 0.0f) f = 0.0f;
        u[0] *= f; u[1] *= f;
    }
    u[2] -= clampf(u[2], -tsw_bound[2], tsw_bound[2]);
    u[0] = clampf(u[0], -TSW_BODY_SPEED, TSW_BODY_SPEED);
    u[1] = clampf(u[1], -TSW_BODY_SPEED, TSW_BODY_SPEED);
    u[2] = clampf(u[2], -TSW_YAW_RATE, TSW_YAW_RATE);
}

/* LtvMpc._guard (total increments) with BodyModel.limit_twist. */
static void guard(const tsw_workspace *ws, float u[3]) {
    float pr[3], inc[3], cl[3], a;
    int c;
    turn_xy(ws->u_prev, -ws->turns[0], pr);
    for (c = 0; c < 3; c++) {
        inc[c] = u[c] - pr[c];
        cl[c] = clampf(inc[c], -tsw_bound[c], tsw_bound[c]);
    }
    a = sqrtf(cl[0] * cl[0] + cl[1] * cl[1]);
    if (a > tsw_bound[0]) { cl[0] *= tsw_bound[0] / a; cl[1] *= tsw_bound[0] / a; }
    for (c = 0; c < 3; c++) u[c] += cl[c] - inc[c];
    u[0] = clampf(u[0], -TSW_BODY_SPEED, TSW_BODY_SPEED);
    u[1] = clampf(u[1], -TSW_BODY_SPEED, TSW_BODY_SPEED);
    u[2] = clampf(u[2], -TSW_YAW_RATE, TSW_YAW_RATE);
    if (!isfinite(u[0] + u[1] + u[2])) { stop(ws, u); return; }
    if (u[0] * u[0] + u[1] * u[1] > TSW_BODY_SPEED * TSW_BODY_SPEED) {
        float s = TSW_BODY_SPEED / sqrtf(u[0] * u[0] + u[1] * u[1]);
        u[0] *= s; u[1] *= s;
    }
}

/* robot.modules.ModuleCommander.command (rate limits on, no cosine scaling). */
static int command(tsw_workspace *ws, const float tw[3], tsw_output *out) {
    float wx[TSW_N_MODULES], wy[TSW_N_MODULES], sp[TSW_N_MODULES], peak = 0.0f, f = 1.0f;
    float vx = tw[0], vy = tw[1], om = tw[2];
    int i, limited = 0;
    for (i = 0; i < TSW_N_MODULES; i++) {
        wx[i] = vx - om * tsw_py[i];
        wy[i] = vy + om * tsw_px[i];
        sp[i] = sqrtf(wx[i] * wx[i] + wy[i] * wy[i]);
        if (sp[i] > peak) peak = sp[i];
    }
    if (peak > TSW_WHEEL_SPEED) {
        limited = 1;
        f = TSW_WHEEL_SPEED / peak;
        vx *= f; vy *= f; om *= f;
        for (i = 0; i < TSW_N_MODULES; i++) sp[i] *= f;
    }
    for (i = 0; i < TSW_N_MODULES; i++) {
        float c = ws->angles[i], v = sp[i], a;
        float d = fmodf(atan2f(wy[i], wx[i]) - c + PI_F, TWO_PI);
        if (d < 0.0f) d += TWO_PI;
        d -= PI_F;
        if (fabsf(d) > HALF_PI) { v = -v; a = c + d - copysignf(PI_F, d); }
        else a = c + d;
        if (fabsf(v) < TSW_REST_SPEED) a = c;
        if (fabsf(a - c) > TSW_STEER_STEP * (1.0f + 1e-9f)) limited = 1;
        a = c + clampf(a - c, -TSW_STEER_STEP, TSW_STEER_STEP);
        if (fabsf(v - ws->cmd_speeds[i]) > TSW_WHEEL_DV * (1.0f + 1e-9f)) {
            limited = 1;
            v = ws->cmd_speeds[i] + clampf(v - ws->cmd_speeds[i], -TSW_WHEEL_DV, TSW_WHEEL_DV);
        }
        out->speeds[i] = v;
        out->angles[i] = a;
        ws->angles[i] = a;
        ws->cmd_speeds[i] = v;
    }
    out->twist[0] = vx; out->twist[1] = vy; out->twist[2] = om;
    return limited;
}

int32_t tsw_step(tsw_workspace *ws, int32_t k, const tsw_window *win, const float pose[3],
                 tsw_output *out) {
    int32_t np, nc, status = TSW_OPTIMAL, iters = 0;
    float ex, ey, eth, ue_prev[3], ubar_prev[TSW_NC_MAX][3], du0[3], u[3], uq[3];
    float slack = 0.0f;
    int j, c, have_du = 0, finite_pose;
    horizon(win, &np, &nc);
    ws->solves = 0;
    ex = pose[0] - win->states[0][0];
    ey = pose[1] - win->states[0][1];
    finite_pose = isfinite(pose[0]) && isfinite(pose[1]) && isfinite(pose[2]);
    eth = isfinite(pose[2]) ? remainderf(pose[2] - win->states[0][2], TWO_PI) : 0.0f;
    /* the controls' frame turns with the reference heading; the heading error filter */
    for (j = 0; j < nc; j++)
        ws->turns[j] = win->states[j][2] - (j == 0 ? ws->thr_prev : win->states[j - 1][2]);
    if (ws->started) {
        float pred = ws->he + ws->u_body[2] * TSW_DT - ws->turns[0];
        float corr = isfinite(pose[2]) ? TSW_HEADING_GAIN * (eth - pred) : 0.0f;
        ws->he = pred + corr;
        ws->turns[0] -= corr;
    } else if (isfinite(pose[2])) {
        ws->he = eth;
    }
    ws->started = 1;
    for (c = 0; c < 3; c++) ue_prev[c] = ws->u_prev[c] - ws->ur_prev[c];
    if (finite_pose) {
        float e_xy = sqrtf(ex * ex + ey * ey), xe0[3];
        int s = k - ws->plan_k, nt, flag;
        if (e_xy > TSW_ERROR_CAP) { float f = TSW_ERROR_CAP / e_xy; ex *= f; ey *= f; }
        xe0[0] = ex; xe0[1] = ey; xe0[2] = eth;
        /* LtvMpc._operating_point, steps 0 .. Nc-2 (all the rows use) */
        for (j = 0; j < nc - 1; j++)
            for (c = 0; c < 3; c++) {
                if (ws->plan_len > 0 && s >= 1 && s < ws->plan_len) {
                    int idx = s + j < ws->plan_len ? s + j : ws->plan_len - 1;
                    ubar_prev[j][c] = ws->plan[idx][c];
                } else {
                    ubar_prev[j][c] = win->controls[j][c] + ue_prev[c];
                }
            }
        PROBE(0);
        cost(ws, win, np, nc, xe0, ue_prev);
        PROBE(1);
        nt = bounds(ws, win, nc, ue_prev, (const float (*)[3])ubar_prev, eth);
        PROBE(2);
        flag = solve(ws, 3 * nc, nt, ws->H, ws->g, ws->A, ws->hard_lo, ws->hard_hi, 0,
                     &iters);
        if (flag == DAQP_EXIT_INFEASIBLE || flag == DAQP_EXIT_ITERLIMIT) {
            /* the hard solve did not touch H or g (DAQP copies what it changes) */
            flag = solve_soft(ws, 3 * nc, nt, &iters);
            if (flag >= 0) { status = TSW_SOFT; slack = ws->x[3 * nc] * TSW_SLACK_SCALE; }
        }
        out->exitflag = flag;
        PROBE(3);
        if (flag >= 0) {
            float ue[3];
            for (c = 0; c < 3; c++) ue[c] = ue_prev[c];
            for (j = 0; j < np; j++)
                for (c = 0; c < 3; c++) {
                    if (j < nc) { ws->plan_du[j][c] = ws->x[3 * j + c]; ue[c] += ws->x[3 * j + c]; }
                    ws->plan[j][c] = win->controls[j][c] + ue[c];
                }
            ws->plan_len = np;
            ws->plan_nc = nc;
            ws->plan_k = k;
            for (c = 0; c < 3; c++) du0[c] = ws->x[c];
            have_du = 1;
        }
    } else {
        status = TSW_BAD_INPUT;
        out->exitflag = 0;
    }
    if (!have_du) {
        int s = k - ws->plan_k;
        if (ws->plan_len > 0 && s >= 1 && s < ws->plan_nc) {
            for (c = 0; c < 3; c++) du0[c] = ws->plan_du[s][c];
            have_du = 1;
            if (status != TSW_BAD_INPUT) status = TSW_FALLBACK_SHIFTED;
        } else if (status != TSW_BAD_INPUT) {
            status = TSW_FALLBACK_STOP;
        }
    }
    out->guard = 0;
    if (have_du) {
        for (c = 0; c < 3; c++) { uq[c] = win->controls[0][c] + ue_prev[c] + du0[c]; u[c] = uq[c]; }
        guard(ws, u);
        for (c = 0; c < 3; c++) if (fabsf(u[c] - uq[c]) > 1e-9f) out->guard = 1;
    } else {
        stop(ws, u);
    }
    for (c = 0; c < 3; c++) { ws->u_prev[c] = u[c]; ws->ur_prev[c] = win->controls[0][c]; }
    ws->thr_prev = win->states[0][2];
    /* LtvMpc._command: the body twist is u turned by -he */
    if (ws->he != 0.0f) turn_xy(u, -ws->he, ws->u_body);
    else for (c = 0; c < 3; c++) ws->u_body[c] = u[c];
    if (command(ws, ws->u_body, out)) out->guard = 1;
    PROBE(4);
    out->status = status;
    out->np = np;
    out->nc = nc;
    out->iterations = iters;
    out->solves = ws->solves;
    out->slack = slack;
    return status;
}

uint32_t tsw_workspace_bytes(void) { return (uint32_t)sizeof(tsw_workspace); }
uint32_t tsw_arena_bytes(void) { return (uint32_t)TSW_ARENA_BYTES; }
uint32_t tsw_arena_peak_bytes(const tsw_workspace *ws) { return (uint32_t)ws->arena_peak; }

