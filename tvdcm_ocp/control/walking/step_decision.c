/* The step adjustment's decision path in C: the touch-down prediction of every single-support
 * tick and, past the trigger, the search over surfaces and step times, the ranking and the checks
 * of each candidate (see step_adjustment.py and step_decision.py, which holds the layouts below).
 *
 * Every operation mirrors the Python reference (controller.WalkingController._adjust,
 * StepAdjuster.solve) in the same order, and the library is built with -ffp-contract=off, so both
 * give the same doubles: Python's floats are C doubles and math.exp, cos, sin are libm's.
 * max(a, b) and min(a, b) are written as Python's: the first argument unless the second is
 * strictly larger (smaller).
 */
#include <math.h>
#include <stddef.h>

typedef long long casadi_int;
int step_adjustment_search_packed(const double **arg, double **res, casadi_int *iw, double *w, int mem);
int step_adjustment_search_packed_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw, casadi_int *sz_w);
int step_adjustment_search_packed_checkout(void);
void step_adjustment_search_packed_release(int mem);

#define N_ROWS 20
#define MAX_TIMINGS 20
#define MAX_SURFACES 64
#define MAX_ARGS 64
#define CAND 6 /* per candidate: duration, e (2), time cost, predicted DCM (2) */

static double pmax(double a, double b) { return b > a ? b : a; }
static double pmin(double a, double b) { return b < a ? b : a; }

/* ---- prediction ------------------------------------------------------------------------- */
enum { P_TAU, P_DS, P_SS_NOW, P_ELAPSED, P_NOMINAL_SS, P_OMEGA, P_CX, P_CY, P_VX, P_VY, P_STANCE_X,
       P_STANCE_Y, P_STANCE_YAW, P_HEEL, P_TOE, P_WIDTH, P_COP_SHARE, P_MIN_SWING, P_MIN_REMAINING,
       P_TIMINGS, P_TIME_WEIGHT, P_DT, P_SIZE };
enum { O_ERROR = 0, O_NOW = 2, O_CONST = 4, O_K = 6, O_CAND = 7 };

typedef struct { double yaw, c, s, low_u, low_v, high_u, high_v; } cop_t;

/* (x, y) of a (n, 3) row-major array at time t, linear on the uniform grid of step dt */
static void at(const double *a, long n, double dt, double t, double *x, double *y) {
    long i = (long)(t / dt);
    i = i < 0 ? 0 : i;
    i = i > n - 2 ? n - 2 : i;
    double w = pmin(pmax(t / dt - (double)i, 0.0), 1.0);
    const double *r = a + 3 * i;
    *x = (1.0 - w) * r[0] + w * r[3];
    *y = (1.0 - w) * r[1] + w * r[4];
}

/* The interval of a sorted grid (n >= 2) that holds x, clamped to 0 .. n - 2: bisect_right's (and
 * numpy's searchsorted(side="right")) index minus one. */
static long interval(const double *t, long n, double x) {
    long lo = 0, hi = n; /* the first index with t[i] > x */
    while (lo < hi) {
        long mid = (lo + hi) / 2;
        if (x < t[mid]) hi = mid; else lo = mid + 1;
    }
    long k = lo - 1;
    k = k < 0 ? 0 : k;
    return k > n - 2 ? n - 2 : k;
}

/* int_0^t s dt of RateIntegral.__call__ */
static double rate_at(const double *t, const double *s, const double *slope, const double *cum, long nr, double x) {
    long k = interval(t, nr, x);
    double h = pmin(pmax(x, t[0]), t[nr - 1]) - t[k];
    return cum[k] + s[k] * h + 0.5 * slope[k] * h * h;
}

static cop_t cop_on_sole(double zx, double zy, double ax, double ay, double yaw, double heel, double toe,
                         double width, double share) {
    cop_t cop;
    double c = cos(yaw), s = sin(yaw);
    double dx = zx - ax, dy = zy - ay;
    double u = c * dx + s * dy, v = -s * dx + c * dy;
    cop.yaw = yaw;
    cop.low_u = pmin(share * (-heel - u), 0.0);
    cop.low_v = pmin(share * (-0.5 * width - v), 0.0);
    cop.high_u = pmax(share * (toe - u), 0.0);
    cop.high_v = pmax(share * (0.5 * width - v), 0.0);
    cop.c = cos(yaw);
    cop.s = sin(yaw);
    return cop;
}

static void capture_offset(double ex, double ey, double phi, const cop_t *cop, double *ox, double *oy) {
    if (phi <= 1.0) {
        *ox = phi * ex;
        *oy = phi * ey;
        return;
    }
    double c = cop->c, s = cop->s;
    double gain = phi / (phi - 1.0);
    double u = pmin(pmax((c * ex + s * ey) * gain, cop->low_u), cop->high_u);
    double v = pmin(pmax((-s * ex + c * ey) * gain, cop->low_v), cop->high_v);
    *ox = phi * ex - (phi - 1.0) * (c * u - s * v);
    *oy = phi * ey - (phi - 1.0) * (s * u + c * v);
}

/* in (P_SIZE); rk2, vrp (n, 3) the plan's reverse-time DCM and VRP; the rate integral's samples
 * (nr); out: error (2), offset now (2), constant-omega offset (2), k, then CAND per candidate. */
int tvdcm_step_predict(const double *in, const double *rk2, const double *vrp, long n, const double *rt,
                       const double *rs, const double *rslope, const double *rcum, long nr, double *out) {
    double tau = in[P_TAU], ds = in[P_DS], ss_now = in[P_SS_NOW], dt = in[P_DT];
    double touchdown = ds + ss_now, omega = in[P_OMEGA];
    double xi_x = in[P_CX] + in[P_VX] / omega, xi_y = in[P_CY] + in[P_VY] / omega;
    double hx, hy, nx, ny, zx, zy;
    at(rk2, n, dt, tau, &hx, &hy);
    at(rk2, n, dt, touchdown, &nx, &ny);
    double ex = xi_x - hx, ey = xi_y - hy;
    at(vrp, n, dt, tau, &zx, &zy);
    cop_t cop = cop_on_sole(zx, zy, in[P_STANCE_X], in[P_STANCE_Y], in[P_STANCE_YAW], in[P_HEEL], in[P_TOE],
                            in[P_WIDTH], in[P_COP_SHARE]);
    double start = rate_at(rt, rs, rslope, rcum, nr, tau);
    out[O_ERROR] = ex;
    out[O_ERROR + 1] = ey;
    capture_offset(ex, ey, exp(rate_at(rt, rs, rslope, rcum, nr, touchdown) - start), &cop, out + O_NOW,
                   out + O_NOW + 1);
    capture_offset(ex, ey, exp(omega * (touchdown - tau)), &cop, out + O_CONST, out + O_CONST + 1);
    /* time_budget: from the shortest admissible swing to the nominal one */
    double nominal = in[P_NOMINAL_SS], durations[MAX_TIMINGS];
    long timings = (long)in[P_TIMINGS], k;
    if (timings < 1 || timings > MAX_TIMINGS) return -1;
    double shortest = pmax(in[P_MIN_SWING], pmin(ss_now, in[P_ELAPSED] + in[P_MIN_REMAINING]));
    if (shortest >= nominal || timings == 1) {
        k = 1;
        durations[0] = nominal;
    } else {
        k = timings;
        for (long i = 0; i < k - 1; i++) durations[i] = shortest + (nominal - shortest) * (double)i / (double)(k - 1);
        durations[k - 1] = nominal;
    }
    out[O_K] = (double)k;
    for (long i = 0; i < k; i++) {
        double d = durations[i], px, py, ox, oy;
        double phi = exp(rate_at(rt, rs, rslope, rcum, nr, ds + d) - start);
        at(rk2, n, dt, ds + d, &px, &py);
        capture_offset(ex, ey, phi, &cop, &ox, &oy);
        double *c = out + O_CAND + CAND * i, dx = px + ox, dy = py + oy, late = nominal - d;
        c[0] = d;
        c[1] = dx - nx;
        c[2] = dy - ny;
        c[3] = in[P_TIME_WEIGHT] * (late * late);
        c[4] = dx;
        c[5] = dy;
    }
    return 0;
}

/* ---- search ------------------------------------------------------------------------------ */
enum { S_B = 0, S_W = 2, S_PRIOR = 5, S_STANCE = 9, S_FOOT1 = 12, S_FOOT2 = 15, S_SIGN = 18, S_REACH = 19,
       S_SOLE = 23, S_SECOND = 26, S_SURFACE_MARGIN, S_CAPTURE_MARGIN, S_FEASIBILITY_TOL, S_TIMINGS, S_SIZE };
/* boxes: (cx, cy, yaw, length, width, height) each; near: box indices, -1 the ground */
enum { R_NONE = 0, R_NO_SURFACE = 1, R_INFEASIBLE = 2, R_EDGE = 3, R_OUTSIDE = 4 };
enum { F_STATUS, F_N_QPS, F_COST, F_X, F_CANDIDATE = 7, F_SURFACE, F_REASON, F_REASON_SURFACE, F_REASON_VALUE,
       F_SIZE };

static int box_contains(const double *b, double x, double y) {
    double c = cos(b[2]), s = sin(b[2]);
    double dx = x - b[0], dy = y - b[1];
    double u = c * dx + s * dy, v = -s * dx + c * dy;
    return fabs(u) <= b[3] / 2 - 0.0 && fabs(v) <= b[4] / 2 - 0.0;
}

static double height_at(const double *boxes, long nboxes, double x, double y) {
    int found = 0;
    double best = 0.0;
    for (long i = 0; i < nboxes; i++) {
        const double *b = boxes + 6 * i;
        if (box_contains(b, x, y) && (!found || b[5] > best)) {
            best = b[5];
            found = 1;
        }
    }
    return best;
}

/* FootPose.sole_xy: 4 corners (x, y), counter-clockwise */
static void sole_xy(double x, double y, double yaw, double heel, double toe, double width, double *q) {
    double c = cos(yaw), s = sin(yaw), w = 0.5 * width, back = -heel, front = toe;
    q[0] = x + c * back - s * -w;  q[1] = y + s * back + c * -w;
    q[2] = x + c * front - s * -w; q[3] = y + s * front + c * -w;
    q[4] = x + c * front - s * w;  q[5] = y + s * front + c * w;
    q[6] = x + c * back - s * w;   q[7] = y + s * back + c * w;
}

/* FootPose.sole_center: the point center_offset ahead of the ankle */
static void sole_center(double x, double y, double yaw, double heel, double toe, double *cx, double *cy) {
    double c = cos(yaw), s = sin(yaw), forward = 0.5 * (toe - heel);
    *cx = x + c * forward - s * 0.0;
    *cy = y + s * forward + c * 0.0;
}

/* step_adjustment.flat_on with the sole enlarged by margin, on a terrain of nboxes boxes */
static int flat_on(const double *boxes, long nboxes, double x, double y, double yaw, double heel, double toe,
                   double width, double height, double margin) {
    if (nboxes == 0) return fabs(height) < 1e-9;
    double q[8], cx, cy, big_heel = heel + margin, big_toe = toe + margin, big_width = width + 2 * margin;
    sole_xy(x, y, yaw, big_heel, big_toe, big_width, q);
    for (int i = 0; i < 4; i++)
        if (!(fabs(height_at(boxes, nboxes, q[2 * i], q[2 * i + 1]) - height) < 1e-9)) return 0;
    sole_center(x, y, yaw, big_heel, big_toe, &cx, &cy);
    return fabs(height_at(boxes, nboxes, cx, cy) - height) < 1e-9;
}

static int on_sole(double px, double py, double x, double y, double yaw, double heel, double toe, double width) {
    double c = cos(yaw), s = sin(yaw);
    double dx = px - x, dy = py - y;
    double u = c * dx + s * dy, v = -s * dx + c * dy;
    return -heel <= u && u <= toe && fabs(v) <= 0.5 * width;
}

/* Andrew's monotone chain (support_polygon.hull_of_sorted) over m points sorted by (x, y) */
static int chain(const double *p, int m, int step, double *out) {
    int len = 0;
    for (int j = 0; j < m; j++) {
        const double *q = p + 2 * (step > 0 ? j : m - 1 - j);
        while (len >= 2) {
            double ox = out[2 * len - 4], oy = out[2 * len - 3], ax = out[2 * len - 2], ay = out[2 * len - 1];
            if ((ax - ox) * (q[1] - oy) - (ay - oy) * (q[0] - ox) > 1e-15) break;
            len--;
        }
        out[2 * len] = q[0];
        out[2 * len + 1] = q[1];
        len++;
    }
    return len;
}

/* step_adjustment.distance_outside_hull of (px, py) to the hull of 8 corners */
static double distance_outside_hull(double px, double py, const double *corners) {
    double p[16], lower[32], upper[32], hull[32];
    for (int i = 0; i < 16; i++) p[i] = corners[i];
    for (int i = 1; i < 8; i++) { /* insertion sort by (x, y) */
        double x = p[2 * i], y = p[2 * i + 1];
        int j = i - 1;
        while (j >= 0 && (p[2 * j] > x || (p[2 * j] == x && p[2 * j + 1] > y))) {
            p[2 * j + 2] = p[2 * j];
            p[2 * j + 3] = p[2 * j + 1];
            j--;
        }
        p[2 * j + 2] = x;
        p[2 * j + 3] = y;
    }
    int nl = chain(p, 8, 1, lower), nu = chain(p, 8, -1, upper), m = 0;
    for (int i = 0; i < nl - 1; i++, m++) { hull[2 * m] = lower[2 * i]; hull[2 * m + 1] = lower[2 * i + 1]; }
    for (int i = 0; i < nu - 1; i++, m++) { hull[2 * m] = upper[2 * i]; hull[2 * m + 1] = upper[2 * i + 1]; }
    int inside = 1;
    for (int i = 0; i < m && inside; i++) {
        int j = (i + 1) % m;
        double ax = hull[2 * i], ay = hull[2 * i + 1], ex = hull[2 * j] - ax, ey = hull[2 * j + 1] - ay;
        inside = ex * (py - ay) - ey * (px - ax) >= 0.0;
    }
    if (inside) return 0.0;
    double best = INFINITY;
    for (int i = 0; i < m; i++) {
        int j = (i + 1) % m;
        double ax = hull[2 * i], ay = hull[2 * i + 1], ex = hull[2 * j] - ax, ey = hull[2 * j + 1] - ay;
        double u = pmin(pmax(((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey), 0.0), 1.0);
        best = pmin(best, hypot(ax + u * ex - px, ay + u * ey - py));
    }
    return best;
}

/* Surface.rows: (cx, cy, yaw, half length, half width) shrunk by margin; the ground unbounded */
static void surface_rows(const double *boxes, long index, double margin, double *r) {
    if (index < 0) {
        r[0] = 0.0; r[1] = 0.0; r[2] = 0.0; r[3] = 1e6; r[4] = 1e6;
        return;
    }
    const double *b = boxes + 6 * index;
    r[0] = b[0]; r[1] = b[1]; r[2] = b[2]; r[3] = b[3] / 2 - margin; r[4] = b[4] / 2 - margin;
}

typedef struct { double cost; int surface, candidate; double x[4]; } ranked_t;

/* Workspace sizes of the compiled search: iw (int64) and w (double) entries. */
void tvdcm_step_search_work(long *n_iw, long *n_w) {
    casadi_int sz_arg, sz_res, sz_iw, sz_w;
    step_adjustment_search_packed_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
    *n_iw = sz_arg > MAX_ARGS || sz_res > MAX_ARGS ? -1 : (long)sz_iw;
    *n_w = (long)sz_w;
}

int tvdcm_step_search_checkout(void) { return step_adjustment_search_packed_checkout(); }
void tvdcm_step_search_release(int mem) { step_adjustment_search_packed_release(mem); }

/* in (S_SIZE); cand: the prediction's out; boxes (nboxes x 6); near (nnear) the candidate surfaces;
 * iw, w, mem: the search's workspace. out (F_SIZE): status 1 chosen, 0 refused (reason, its surface
 * and value), -1 a search call failed (then the caller solves in Python); QPs solved; the chosen
 * cost, x (4), candidate and surface (an index into near). */
int tvdcm_step_search(const double *in, const double *cand, const double *boxes, long nboxes, const long *near,
                      long nnear, casadi_int *iw, double *w, int mem, double *out) {
    long k = (long)cand[O_K], timings = (long)in[S_TIMINGS];
    const double *c0 = cand + O_CAND;
    int second = in[S_SECOND] != 0.0;
    double heel = in[S_SOLE], toe = in[S_SOLE + 1], width = in[S_SOLE + 2];
    double margin = in[S_SURFACE_MARGIN];
    const double *f1 = in + S_FOOT1, *f2 = in + S_FOOT2, *st = in + S_STANCE;
    if (k < 1 || k > timings || timings > MAX_TIMINGS || nnear > MAX_SURFACES) return -2;
    /* surface_of(foot 2): the highest block containing its sole centre, else the ground */
    long surface2 = -1;
    if (second) {
        double cx, cy, best = 0.0;
        sole_center(f2[0], f2[1], f2[2], heel, toe, &cx, &cy);
        for (long i = 0; i < nboxes; i++) {
            const double *b = boxes + 6 * i;
            if (box_contains(b, cx, cy) && b[5] > best) {
                best = b[5];
                surface2 = i;
            }
        }
    }
    double packed[36 + 3 * MAX_TIMINGS + N_ROWS + 1];
    for (int i = 0; i < 18; i++) packed[i] = in[i]; /* b, w, prior, stance, foot 1, foot 2 */
    packed[18] = in[S_SIGN];
    for (int i = 0; i < 4; i++) packed[19 + i] = in[S_REACH + i];
    for (int i = 0; i < 3; i++) packed[33 + i] = in[S_SOLE + i];
    double *E = packed + 36, *time_cost = E + 2 * timings, *rows_on = time_cost + timings;
    for (long i = 0; i < timings; i++) {
        const double *c = c0 + CAND * (i < k - 1 ? i : k - 1);
        E[2 * i] = c[1];
        E[2 * i + 1] = c[2];
        time_cost[i] = c[3];
    }
    rows_on[N_ROWS] = second ? 1.0 : 0.0;
    ranked_t ranked[MAX_SURFACES * MAX_TIMINGS];
    int n_ranked = 0, n_qps = 0;
    out[F_REASON] = R_NO_SURFACE;
    out[F_REASON_SURFACE] = -1;
    out[F_REASON_VALUE] = 0.0;
    double X[4 * MAX_TIMINGS], cost[MAX_TIMINGS], violation[MAX_TIMINGS];
    for (long si = 0; si < nnear; si++) {
        long surface = near[si];
        int ground = surface < 0, ground2 = surface2 < 0;
        for (int i = 0; i < N_ROWS; i++) rows_on[i] = 1.0;
        for (int i = 4; i < 12; i++) rows_on[i] = ground ? 0.0 : 1.0;
        for (int i = 2; i < 4; i++) rows_on[i] = second ? 1.0 : 0.0;
        for (int i = 12; i < N_ROWS; i++) rows_on[i] = ground2 ? 0.0 : 1.0;
        surface_rows(boxes, surface, margin, packed + 23);
        surface_rows(boxes, second ? surface2 : surface, margin, packed + 28);
        const double *arg[MAX_ARGS] = {packed};
        double *res[MAX_ARGS] = {X, cost, violation};
        if (step_adjustment_search_packed(arg, res, iw, w, mem)) return -1;
        n_qps += (int)k;
        for (long i = 0; i < k; i++) {
            const double *x = X + 4 * i;
            if (violation[i] <= in[S_FEASIBILITY_TOL] && isfinite(cost[i] + x[0] + x[1] + x[2] + x[3])) {
                ranked_t *r = ranked + n_ranked++;
                r->cost = cost[i];
                r->surface = (int)si;
                r->candidate = (int)i;
                for (int j = 0; j < 4; j++) r->x[j] = x[j];
            } else {
                out[F_REASON] = R_INFEASIBLE;
                out[F_REASON_SURFACE] = (double)si;
                out[F_REASON_VALUE] = violation[i];
            }
        }
    }
    for (int i = 1; i < n_ranked; i++) { /* stable: ties keep the surface, then step-time order */
        ranked_t r = ranked[i];
        int j = i - 1;
        while (j >= 0 && ranked[j].cost > r.cost) {
            ranked[j + 1] = ranked[j];
            j--;
        }
        ranked[j + 1] = r;
    }
    out[F_N_QPS] = (double)n_qps;
    double corners[16];
    sole_xy(st[0], st[1], st[2], heel, toe, width, corners);
    for (int i = 0; i < n_ranked; i++) {
        const ranked_t *r = ranked + i;
        long surface = near[r->surface];
        double height = surface < 0 ? 0.0 : boxes[6 * surface + 5];
        double x = f1[0] + r->x[0], y = f1[1] + r->x[1], yaw = f1[2];
        if (!flat_on(boxes, nboxes, x, y, yaw, heel, toe, width, height, 0.5 * margin)) {
            out[F_REASON] = R_EDGE;
            out[F_REASON_SURFACE] = (double)r->surface;
            continue;
        }
        const double *dcm = c0 + CAND * r->candidate + 4;
        double outside = 0.0;
        if (!(on_sole(dcm[0], dcm[1], st[0], st[1], st[2], heel, toe, width)
              || on_sole(dcm[0], dcm[1], x, y, yaw, heel, toe, width))) {
            sole_xy(x, y, yaw, heel, toe, width, corners + 8);
            outside = distance_outside_hull(dcm[0], dcm[1], corners);
        }
        if (outside > in[S_CAPTURE_MARGIN]) {
            out[F_REASON] = R_OUTSIDE;
            out[F_REASON_VALUE] = outside;
            continue;
        }
        out[F_STATUS] = 1.0;
        out[F_COST] = r->cost;
        for (int j = 0; j < 4; j++) out[F_X + j] = r->x[j];
        out[F_CANDIDATE] = (double)r->candidate;
        out[F_SURFACE] = (double)r->surface;
        return 1;
    }
    out[F_STATUS] = 0.0;
    return 0;
}

/* ---- the adjusted footsteps ----------------------------------------------------------------- */
static double max4(double a, double b, double c, double d) { return pmax(pmax(pmax(a, b), c), d); }
static double min4(double a, double b, double c, double d) { return pmin(pmin(pmin(a, b), c), d); }

/* footsteps._overlap: separating axes of two sole rectangles given as 4 corners (x, y) each */
static int overlap(const double *a, const double *b) {
    const double e[8] = {a[2] - a[0], a[3] - a[1], a[4] - a[2], a[5] - a[3],
                         b[2] - b[0], b[3] - b[1], b[4] - b[2], b[5] - b[3]};
    for (int k = 0; k < 4; k++) {
        double ex = e[2 * k], ey = e[2 * k + 1], pa[4], pb[4];
        for (int i = 0; i < 4; i++) {
            pa[i] = ex * a[2 * i + 1] - ey * a[2 * i];
            pb[i] = ex * b[2 * i + 1] - ey * b[2 * i];
        }
        if (max4(pa[0], pa[1], pa[2], pa[3]) < min4(pb[0], pb[1], pb[2], pb[3])
            || max4(pb[0], pb[1], pb[2], pb[3]) < min4(pa[0], pa[1], pa[2], pa[3]))
            return 0;
    }
    return 1;
}

enum { A_SOLE = 0, A_LEFT = 3, A_RIGHT = 6, A_LANDED_LEFT = 9, A_LANDED_RIGHT = 12, A_N_POSES = 15, A_POSES = 16,
       A_SHIFT = 24, A_SS = 30, A_PREVIEW = 31, A_FINAL_DS, A_FINAL_HOLD, A_DURATION, A_SIZE };
enum { Q_HOLD = 0, Q_STEPS = 1 };
enum { E_OK = 0, E_STEP = 1, E_LANDED = 2, E_PREVIEW_STEP = 3, E_HOLD = 4, E_NOT_FINITE = 5 };

/* step_adjustment.adjusted_plan and controller.preview on numbers: steps (m x 7: side 0 left / 1
 * right, x, y, z, yaw, ds, ss) of the walk from the adjusted footstep on; in (A_SIZE): sole, both
 * feet before it and the landed ones (x, y, yaw), the adjusted poses (1 or 2, x, y, z, yaw), the
 * shift of each side (has, x, y), the adjusted single support [s], the preview's footsteps and
 * final double support, its hold and duration [s]. out: the preview's hold, then m x 5 (x, y, z,
 * yaw, changed). Returns E_OK or the failing check, with its step in *where. */
int tvdcm_step_footsteps(const double *in, const double *steps, long m, const double *boxes, long nboxes,
                         double *out, long *where) {
    double heel = in[A_SOLE], toe = in[A_SOLE + 1], width = in[A_SOLE + 2];
    long n_poses = (long)in[A_N_POSES];
    const double *shift_left = in + A_SHIFT, *shift_right = in + A_SHIFT + 3;
    double *q = out + Q_STEPS;
    *where = -1;
    for (long i = 0; i < m; i++) {
        const double *s = steps + 7 * i;
        q[5 * i] = s[1]; q[5 * i + 1] = s[2]; q[5 * i + 2] = s[3]; q[5 * i + 3] = s[4]; q[5 * i + 4] = 0.0;
    }
    for (long i = 0; i < n_poses && i < m; i++) {
        for (int k = 0; k < 4; k++) q[5 * i + k] = in[A_POSES + 4 * i + k];
        q[5 * i + 4] = 1.0;
    }
    long n_shift = (long)(shift_left[0] != 0.0) + (long)(shift_right[0] != 0.0);
    if (n_shift) {
        /* the mean of the shifts in the order they were given (the swinging side first): a sum of
         * one or two terms, which either order gives to the bit */
        double lx = 0.0, ly = 0.0;
        if (shift_left[0] != 0.0) { lx = lx + shift_left[1]; ly = ly + shift_left[2]; }
        if (shift_right[0] != 0.0) { lx = lx + shift_right[1]; ly = ly + shift_right[2]; }
        lx = lx / (double)n_shift;
        ly = ly / (double)n_shift;
        for (long i = n_poses; i < m; i++) {
            const double *s = steps + 7 * i, *d = s[0] == 0.0 ? shift_left : shift_right;
            double dx = d[0] != 0.0 ? d[1] : 0.0, dy = d[0] != 0.0 ? d[2] : 0.0;
            double c = cos(s[4]), sn = sin(s[4]);
            double along = c * dx + sn * dy, side = -sn * lx + c * ly;
            double x = s[1] + along * c - side * sn, y = s[2] + along * sn + side * c;
            if (flat_on(boxes, nboxes, x, y, s[4], heel, toe, width, s[3], 0.0)) {
                q[5 * i] = x;
                q[5 * i + 1] = y;
                q[5 * i + 4] = 1.0;
            }
        }
    }
    for (long i = 0; i < m; i++)
        for (int k = 0; k < 4; k++)
            if (!isfinite(q[5 * i + k])) { *where = i; return E_NOT_FINITE; }
    for (int k = A_LANDED_LEFT; k < A_N_POSES; k++)
        if (!isfinite(in[k])) return E_NOT_FINITE;
    /* FootstepPlan._check_steps from the adjusted footstep: each landing against the other foot */
    double corners[2][8];
    sole_xy(in[A_LEFT], in[A_LEFT + 1], in[A_LEFT + 2], heel, toe, width, corners[0]);
    sole_xy(in[A_RIGHT], in[A_RIGHT + 1], in[A_RIGHT + 2], heel, toe, width, corners[1]);
    for (long i = 0; i < m; i++) {
        int side = steps[7 * i] != 0.0;
        double landing[8];
        sole_xy(q[5 * i], q[5 * i + 1], q[5 * i + 3], heel, toe, width, landing);
        if (overlap(landing, corners[!side])) { *where = i; return E_STEP; }
        for (int k = 0; k < 8; k++) corners[side][k] = landing[k];
    }
    /* FootstepPlan.ahead: the hold, the landed feet, the first footstep against the stance foot */
    long preview = (long)in[A_PREVIEW];
    preview = preview < m ? preview : m;
    double hold = in[A_FINAL_HOLD], total = 0.0;
    for (long i = 0; i < preview; i++) {
        double ss = i == 0 ? in[A_SS] : steps[7 * i + 6];
        total = total + (steps[7 * i + 5] + ss);
    }
    hold += in[A_DURATION] - (total + in[A_FINAL_DS] + hold);
    out[Q_HOLD] = hold;
    if (!isfinite(hold)) return E_NOT_FINITE;
    if (hold < 0) return E_HOLD;
    double landed[2][8];
    sole_xy(in[A_LANDED_LEFT], in[A_LANDED_LEFT + 1], in[A_LANDED_LEFT + 2], heel, toe, width, landed[0]);
    sole_xy(in[A_LANDED_RIGHT], in[A_LANDED_RIGHT + 1], in[A_LANDED_RIGHT + 2], heel, toe, width, landed[1]);
    if (overlap(landed[0], landed[1])) return E_LANDED;
    int stepped = 0; /* sides that have stepped (bit 0 left, 1 right): from then on the plan's checks stand */
    for (long i = 0; i < preview && stepped != 3; i++) {
        int side = steps[7 * i] != 0.0;
        if (!(stepped & (1 << !side))) {
            double *landing = landed[side];
            sole_xy(q[5 * i], q[5 * i + 1], q[5 * i + 3], heel, toe, width, landing);
            if (overlap(landing, landed[!side])) { *where = i; return E_PREVIEW_STEP; }
        }
        stepped |= 1 << side;
    }
    return E_OK;
}

/* ---- the touch-down DCM's sensitivity to the footholds ---------------------------------------- */
#define MAX_KNOTS 256

/* planning.capture.foot_sensitivity: b (2 + S) of the plan's DCM at sample k to each foot (the
 * initial left, right, then footstep j's as 2 + j), for steps (S x 3: side 0 left / 1 right, ds,
 * ss [s]) and the final double support and hold [s]; t, omega, omega_dot: the plan's grid (n). */
int tvdcm_foot_sensitivity(const double *t, const double *omega, const double *omega_dot, long n, double dt, long k,
                           const double *steps, long n_steps, double final_ds, double final_hold, double *b) {
    double times[MAX_KNOTS], pk1[MAX_KNOTS], pk2[MAX_KNOTS];
    int owner[MAX_KNOTS][2], count[MAX_KNOTS];
    long K = 0, feet[2] = {0, 1};
    if (k < 0 || k >= n || 2 * n_steps + 3 > MAX_KNOTS) return -1;
    double now = 0.0;
    times[K] = 0.0; owner[K][0] = 0; owner[K][1] = 1; count[K++] = 2;
    for (long j = 0; j < n_steps; j++) {
        int side = steps[3 * j] != 0.0;
        long stance = feet[!side];
        now += steps[3 * j + 1];
        times[K] = now; owner[K][0] = (int)stance; count[K++] = 1;
        now += steps[3 * j + 2];
        times[K] = now; owner[K][0] = (int)stance; count[K++] = 1;
        feet[side] = 2 + j;
    }
    now += final_ds;
    times[K] = now; owner[K][0] = (int)feet[0]; owner[K][1] = (int)feet[1]; count[K++] = 2;
    if (final_hold > 0) {
        times[K] = now + final_hold; owner[K][0] = (int)feet[0]; owner[K][1] = (int)feet[1]; count[K++] = 2;
    }
    for (long m = 0; m < K; m++) pk1[m] = pk2[m] = 0.0;
    /* _weights_from: W_j = p_j d_j + p_{j-1} c_{j-1}, p the running product of a, blended onto the knots */
    double half = 0.5 * dt, p = 1.0, p_prev = 0.0, c_prev = 0.0;
    long m = n - k;
    for (long j = 0; j < m; j++) {
        double s0 = omega[k + j] - omega_dot[k + j] / omega[k + j];
        double w = 0.0;
        if (j < m - 1) {
            double s1 = omega[k + j + 1] - omega_dot[k + j + 1] / omega[k + j + 1];
            w = 0.0 + p * (half * s0);
            if (j > 0) w = w + p_prev * c_prev;
            double a = 1.0 - half * (s1 + s0 * (1.0 - dt * s1));
            c_prev = half * s1 * (1.0 - dt * s0);
            p_prev = p;
            p = j == 0 ? a : p * a;
        } else {
            w = 0.0 + p_prev * c_prev;
            if (m == 1) w = 0.0;
        }
        /* _blend: the knot segment of t_j and its Hermite blend */
        double tj = t[k + j];
        long i = interval(times, K, tj);
        double u = (tj - times[i]) / (times[i + 1] - times[i]);
        u = u < 0.0 ? 0.0 : (u > 1.0 ? 1.0 : u);
        double h = u * u * (3.0 - 2.0 * u);
        pk1[i] += w * (1.0 - h);
        pk2[i + 1] += w * h;
    }
    double w_f = p;
    long F = 2 + n_steps;
    for (long f = 0; f < F; f++) b[f] = 0.0;
    for (long q = 0; q < K; q++) {
        double share = (pk1[q] + pk2[q]) * (1.0 / (double)count[q]);
        for (int r = 0; r < count[q]; r++) b[owner[q][r]] += share;
    }
    for (long f = 0; f < F; f++) {
        double terminal = (f == feet[0] ? 0.5 : 0.0) + (f == feet[1] ? 0.5 : 0.0);
        b[f] = b[f] + w_f * terminal;
    }
    return 0;
}
