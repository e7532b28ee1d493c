/* tvdcm_planner.c - API and driver of the planner (see the header).
 *
 * The generated stages (tvdcm_kernel.c, tvdcm_ocp.planning.pipeline_casadi.c_stages) compute the
 * segment table, the terminal conditions and the MPC's Riccati sweeps; this driver computes the
 * per-sample work itself, writing every number once where the caller reads it:
 *   1. segment table of the footstep window (stage), each segment's constants and sample range;
 *   2. from t_f down to 0, two samples per step: the reverse-time omega recursion, the DCM
 *      recursion LAG samples behind (copying the VRP rows, complete there, into the plan's) and the
 *      references of two samples LEAD samples ahead (the terminal conditions at t_f from a stage).
 *      The operations are plan_function's in its order: the reverse-time plan is the Python
 *      planner's to the bit (the MPC window amplifies a last-bit change of it to ~1e-11 relative);
 *   3. the MPC window (if TVDCM_MPC_HORIZON > 0) overwrites samples 0..N of DCM, velocity, VRP;
 *   4. from 0 up: the forward CoM recursion and alpha, the CoM rates, force (and eCMP with the MPC)
 *      and the admissibility checks, with constants hoisted out of the samples (within ~1e-15
 *      relative of plan_function): with quads (below) the outputs four samples at a time AHEAD
 *      samples behind the recursion, so that the latency-bound recursion and the throughput-bound
 *      outputs overlap; else block by block, the recursion, then two samples at a time the outputs.
 * x and y, or two samples, go through SSE2's packed doubles where the operations match lane by lane:
 * each lane does the scalar code's IEEE operations, so the numbers are the same (-DTVDCM_NO_SSE2: a
 * pair of doubles instead, the same numbers again). With GCC on x86-64 glibc the per-sample passes
 * are also compiled for AVX2, picked at load by the CPU (see CLONED), the same numbers once more;
 * there (or compiled for AVX) a sample's x, y, z (the DCM and CoM steps) and four samples' rows (the
 * forward outputs) go through quads of doubles, one AVX register, the same way (TVDCM_V4). */
#include "tvdcm_planner.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "tvdcm_kernel.h"

/* Two doubles, each lane doing the IEEE operations scalar code would do (so the same bits): SSE2's
 * packed doubles on x86 (all of x86-64), a pair of doubles elsewhere or with -DTVDCM_NO_SSE2. */
#if defined(__SSE2__) && !defined(TVDCM_NO_SSE2)
#include <emmintrin.h>
typedef __m128d v2;
static inline v2 v2_set(double lo, double hi) { return _mm_set_pd(hi, lo); }
static inline v2 v2_dup(double x) { return _mm_set1_pd(x); }
static inline v2 v2_load(const double* p) { return _mm_loadu_pd(p); }
static inline void v2_store(double* p, v2 a) { _mm_storeu_pd(p, a); }
static inline void v2_store_lo(double* p, v2 a) { _mm_store_sd(p, a); }
static inline void v2_store_hi(double* p, v2 a) { _mm_storeh_pd(p, a); }
static inline void v2_store_lane(double* p, v2 a, int hi) { if (hi) _mm_storeh_pd(p, a); else _mm_store_sd(p, a); }
static inline double v2_lo(v2 a) { return _mm_cvtsd_f64(a); }
static inline double v2_hi(v2 a) { return _mm_cvtsd_f64(_mm_unpackhi_pd(a, a)); }
static inline v2 v2_lows(v2 a, v2 b) { return _mm_unpacklo_pd(a, b); }   /* (a.lo, b.lo) */
static inline v2 v2_highs(v2 a, v2 b) { return _mm_unpackhi_pd(a, b); }  /* (a.hi, b.hi) */
static inline v2 v2_add(v2 a, v2 b) { return _mm_add_pd(a, b); }
static inline v2 v2_sub(v2 a, v2 b) { return _mm_sub_pd(a, b); }
static inline v2 v2_mul(v2 a, v2 b) { return _mm_mul_pd(a, b); }
static inline v2 v2_div(v2 a, v2 b) { return _mm_div_pd(a, b); }
static inline v2 v2_sqrt(v2 a) { return _mm_sqrt_pd(a); }
static inline v2 v2_lo_hi(v2 a, v2 b) { return _mm_move_sd(b, a); }         /* (a.lo, b.hi) */
static inline int v2_positive3(v2 a, v2 b, v2 c) { /* every lane of a, b, c > 0 */
  const v2 zero = _mm_setzero_pd();
  return _mm_movemask_pd(_mm_and_pd(_mm_and_pd(_mm_cmpgt_pd(a, zero), _mm_cmpgt_pd(b, zero)), _mm_cmpgt_pd(c, zero))) == 3;
}
#else
typedef struct { double lo, hi; } v2;
static inline v2 v2_set(double lo, double hi) { v2 r; r.lo = lo; r.hi = hi; return r; }
static inline v2 v2_dup(double x) { return v2_set(x, x); }
static inline v2 v2_load(const double* p) { return v2_set(p[0], p[1]); }
static inline void v2_store(double* p, v2 a) { p[0] = a.lo; p[1] = a.hi; }
static inline void v2_store_lo(double* p, v2 a) { *p = a.lo; }
static inline void v2_store_hi(double* p, v2 a) { *p = a.hi; }
static inline void v2_store_lane(double* p, v2 a, int hi) { *p = hi ? a.hi : a.lo; }
static inline double v2_lo(v2 a) { return a.lo; }
static inline double v2_hi(v2 a) { return a.hi; }
static inline v2 v2_lows(v2 a, v2 b) { return v2_set(a.lo, b.lo); }
static inline v2 v2_highs(v2 a, v2 b) { return v2_set(a.hi, b.hi); }
static inline v2 v2_add(v2 a, v2 b) { return v2_set(a.lo + b.lo, a.hi + b.hi); }
static inline v2 v2_sub(v2 a, v2 b) { return v2_set(a.lo - b.lo, a.hi - b.hi); }
static inline v2 v2_mul(v2 a, v2 b) { return v2_set(a.lo * b.lo, a.hi * b.hi); }
static inline v2 v2_div(v2 a, v2 b) { return v2_set(a.lo / b.lo, a.hi / b.hi); }
static inline v2 v2_sqrt(v2 a) { return v2_set(sqrt(a.lo), sqrt(a.hi)); }
static inline v2 v2_lo_hi(v2 a, v2 b) { return v2_set(a.lo, b.hi); }
static inline int v2_positive3(v2 a, v2 b, v2 c) {
  return isgreater(a.lo, 0.0) & isgreater(a.hi, 0.0) & isgreater(b.lo, 0.0) & isgreater(b.hi, 0.0)
         & isgreater(c.lo, 0.0) & isgreater(c.hi, 0.0);
}
#endif

#define WINDOW_SIZE (13 + 7 * TVDCM_N_STEPS)
#define N_ROWS 12 /* rows of a segment column */
#define N TVDCM_N_SAMPLES

/* A segment of the references: local time s = (t - t0) / dur; ZMP p0 + dp h(s); height z0 + dz q(s),
 * dz1 = dz / dur; dur2 = dur^2; phase kind, step index. Each number is there twice, as a pair of
 * doubles for the two samples of references_pair; p0, dp as x y z x y z: two samples' rows as three
 * pairs (x0 y0, z0 x1, y1 z1) load from p0, p0 + 2, p0 + 4. */
struct segment_constants {
  double t0[2], dur[2], dur2[2], p0[6], dp[6], z0[2], dz[2], dz1[2], kind[2], step[2];
};

struct tvdcm_planner {
  const casadi_real* arg[TVDCM_KERNEL_SZ_ARG];
  casadi_real* res[TVDCM_KERNEL_SZ_RES];
  casadi_int iw[TVDCM_KERNEL_SZ_IW + 1];
  double window[WINDOW_SIZE];
  double params[5];
  double com0[3], constant_omega[1], dcm0[3], dcm_dot0[3], from_plan[1], weights[4];
  double table[N_ROWS * TVDCM_N_SEGMENTS], breaks[TVDCM_N_SEGMENTS + 1];
  double rate[N];                     /* b = omega - omega_dot / omega (eq. 10) [1/s] */
  double state[9], omega0[1], vrp_f[3]; /* reverse-recursion state at t_f */
  struct segment_constants seg[TVDCM_N_SEGMENTS];
  int first[TVDCM_N_SEGMENTS + 1], full[TVDCM_N_SEGMENTS]; /* sample ranges of the segments */
#if TVDCM_MPC_HORIZON > 0
  double mpc_s[2][9], mpc_x[2][6];    /* Riccati (P, p) and rollout states (double buffered) */
  double gains[5 * TVDCM_MPC_HORIZON], stage[TVDCM_MPC_HORIZON]; /* K_k, k_k; stage flags */
#endif
  casadi_real w[TVDCM_KERNEL_SZ_W + 1]; /* the stages' work array */
};

size_t tvdcm_planner_workspace_bytes(void) { return sizeof(struct tvdcm_planner); }

size_t tvdcm_plan_result_bytes(void) { return sizeof(tvdcm_plan_result); }

tvdcm_planner* tvdcm_planner_init(void* memory, size_t bytes) {
  if (!memory || bytes < sizeof(struct tvdcm_planner) || ((uintptr_t)memory % sizeof(double)) != 0) return NULL;
  memset(memory, 0, sizeof(struct tvdcm_planner));
  return (tvdcm_planner*)memory;
}

tvdcm_planner* tvdcm_planner_create(void) {
  void* memory = malloc(sizeof(struct tvdcm_planner));
  return memory ? tvdcm_planner_init(memory, sizeof(struct tvdcm_planner)) : NULL;
}

void tvdcm_planner_destroy(tvdcm_planner* planner) { free(planner); }

const char* tvdcm_status_string(int status) {
  switch (status) {
    case TVDCM_OK: return "ok";
    case TVDCM_ERR_NULL: return "NULL argument";
    case TVDCM_ERR_NOT_FINITE: return "request contains a non-finite number";
    case TVDCM_ERR_DURATION: return "a duration, dt, com_height or mass is not positive";
    case TVDCM_ERR_SIDE: return "a step side is neither left (0) nor right (1)";
    case TVDCM_ERR_SAMPLES: return "the request's duration and dt do not give TVDCM_N_SAMPLES samples";
    case TVDCM_ERR_KERNEL: return "the generated kernel failed";
    case TVDCM_ERR_INADMISSIBLE: return "inadmissible plan: alpha^2 <= 0 or omega <= 0 (CoM not above the eCMP, zdd <= -g, or dt too large)";
    default: return "unknown status";
  }
}

void tvdcm_request_defaults(tvdcm_request* r) {
  if (!r) return;
  memset(r, 0, sizeof(*r));
  r->sole_heel = 0.10; r->sole_toe = 0.10; r->sole_width = 0.13;
  r->final_ds_duration = 0.33;
  r->dt = 0.005; r->com_height = 0.85; r->mass = 90.0;
  r->zmp_ds_end = 0.0; r->zmp_ss_end = 0.04;
  r->dcm0_from_plan = 1;
  r->mpc_q = 1.0; r->mpc_r = 1e-4; r->mpc_f_pos = 1e6; r->mpc_f_vel = 1e6;
}

static int all_finite(const double* x, int n) {
  int i;
  for (i = 0; i < n; ++i) if (!isfinite(x[i])) return 0;
  return 1;
}

static void put_pose(double* out, const tvdcm_pose* p) {
  out[0] = p->x; out[1] = p->y; out[2] = p->z; out[3] = p->yaw;
}

/* Check the packed inputs (the kernel's input layout, tvdcm_ocp.planning.references_casadi). */
static int check(const tvdcm_planner* pl) {
  int i;
  double duration = 0.0;
  const double* w = pl->window;
  if (!all_finite(pl->window, WINDOW_SIZE) || !all_finite(pl->params, 5) || !all_finite(pl->com0, 3)
      || !all_finite(pl->dcm0, 3) || !all_finite(pl->dcm_dot0, 3) || !all_finite(pl->weights, 4))
    return TVDCM_ERR_NOT_FINITE;
  for (i = 0; i < TVDCM_N_STEPS; ++i) {
    const double* o = w + 13 + 7 * i;
    if (o[0] != (double)TVDCM_LEFT && o[0] != (double)TVDCM_RIGHT) return TVDCM_ERR_SIDE;
    if (!(o[5] > 0.0) || !(o[6] > 0.0)) return TVDCM_ERR_DURATION;
    duration += o[5] + o[6];
  }
  if (!(w[11] > 0.0) || !(w[12] >= 0.0) || !(pl->params[0] > 0.0) || !(pl->params[1] > 0.0)
      || !(pl->params[2] > 0.0) || !(w[8] > 0.0) || !(w[9] > 0.0) || !(w[10] > 0.0)
      || !(pl->weights[1] > 0.0) || pl->weights[0] < 0.0 || pl->weights[2] < 0.0 || pl->weights[3] < 0.0)
    return TVDCM_ERR_DURATION;
  duration += w[11]; /* summed in the order of FootstepPlan.duration */
  duration += w[12];
  if ((long)floor(duration / pl->params[0] + 1e-9) + 1 != TVDCM_N_SAMPLES) return TVDCM_ERR_SAMPLES;
  return TVDCM_OK;
}

/* Pack the request in the kernel's input layout (tvdcm_ocp.planning.references_casadi). */
static int pack(tvdcm_planner* pl, const tvdcm_request* r) {
  int i;
  put_pose(pl->window + 0, &r->initial_left);
  put_pose(pl->window + 4, &r->initial_right);
  pl->window[8] = r->sole_heel; pl->window[9] = r->sole_toe; pl->window[10] = r->sole_width;
  pl->window[11] = r->final_ds_duration; pl->window[12] = r->final_hold;
  for (i = 0; i < TVDCM_N_STEPS; ++i) {
    const tvdcm_step* s = &r->steps[i];
    double* o = pl->window + 13 + 7 * i;
    if (s->side != TVDCM_LEFT && s->side != TVDCM_RIGHT) return TVDCM_ERR_SIDE;
    o[0] = (double)s->side;
    put_pose(o + 1, &s->pose);
    o[5] = s->ds_duration; o[6] = s->ss_duration;
  }
  pl->params[0] = r->dt; pl->params[1] = r->com_height; pl->params[2] = r->mass;
  pl->params[3] = r->zmp_ds_end; pl->params[4] = r->zmp_ss_end;
  memcpy(pl->com0, r->com0, sizeof(pl->com0));
  memcpy(pl->dcm0, r->dcm0, sizeof(pl->dcm0));
  memcpy(pl->dcm_dot0, r->dcm_dot0, sizeof(pl->dcm_dot0));
  pl->constant_omega[0] = r->constant_omega ? 1.0 : 0.0;
  pl->from_plan[0] = r->dcm0_from_plan ? 1.0 : 0.0;
  pl->weights[0] = r->mpc_q; pl->weights[1] = r->mpc_r; pl->weights[2] = r->mpc_f_pos; pl->weights[3] = r->mpc_f_vel;
  return check(pl);
}

#define CALL(f) do { if (f(pl->arg, pl->res, pl->iw, pl->w, 0)) return TVDCM_ERR_KERNEL; } while (0)

/* The driver's passes. -DTVDCM_PASSES_APART keeps them out of line (GCC, Clang), for a profile per
 * pass (scripts/bench_planner.py counts instructions with callgrind); the numbers are the same. */
#if defined(TVDCM_PASSES_APART) && defined(__GNUC__)
#define PASS __attribute__((noinline)) static
#else
#define PASS static
#endif

/* The per-sample passes also as AVX2 clones, the one for the CPU picked once at load (GCC's
 * target_clones, an ifunc: x86-64 glibc). VEX's three-operand instructions need no register copies
 * (about a fifth fewer instructions), the vectoriser's loops get four lanes and the AVX2 clone runs
 * the quads (TVDCM_V4). AVX2 without FMA (a separate ISA extension, not enabled here) cannot contract
 * a multiply-add, and each lane does the same IEEE operations: the same numbers. -DTVDCM_NO_AVX2: the
 * SSE2 code alone. */
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 6 && defined(__x86_64__) && defined(__linux__) \
    && defined(__GLIBC__) && defined(__SSE2__) && !defined(TVDCM_NO_SSE2) && !defined(TVDCM_NO_AVX2) \
    && !defined(__AVX2__)
#define TVDCM_CLONES
#define CLONED __attribute__((target_clones("avx2", "default")))
#else
#define CLONED
#endif
/* (a function a clone calls is compiled for the clone's target only where it is inlined) */
#if defined(__GNUC__)
#define INLINED __attribute__((always_inline))
#else
#define INLINED
#endif

/* Four doubles (GCC's vector extension, also Clang's), each lane doing the scalar code's IEEE
 * operations again, where they are one AVX register: compiled for AVX, or in the AVX2 clones (see
 * CLONED). quads() says whether this code runs them: in the clones whether the CPU has AVX2, i.e. the
 * AVX2 clone runs (the other one, on other CPUs, would split each quad into SSE2 pairs through memory,
 * about twice as slow: it runs the pairs). v4_shuffle picks lanes: 0-3 of a, 4-7 of b. */
#if defined(__SSE2__) && !defined(TVDCM_NO_SSE2) && !defined(TVDCM_NO_AVX2) && defined(__GNUC__) \
    && defined(__has_builtin) && (defined(__AVX__) || defined(TVDCM_CLONES))
#if __has_builtin(__builtin_shufflevector)
#define TVDCM_V4
typedef double v4 __attribute__((vector_size(32)));
typedef long long v4i __attribute__((vector_size(32))); /* a comparison's lanes: -1 true, 0 false */
typedef double v4u __attribute__((vector_size(32), aligned(8), may_alias)); /* in memory, unaligned */
/* macros, not functions: a function passing a v4 by value warns outside the AVX clones (-Wpsabi) */
#define v4_shuffle __builtin_shufflevector
#define v4_dup(x) ((v4){(x), (x), (x), (x)})
#define v4_load(p) ((v4)*(const v4u*)(p))
#define v4_store(p, a) (*(v4u*)(p) = (a))
#ifdef __AVX__
#define quads() 1
#else
#define quads() __builtin_cpu_supports("avx2")
#endif
#endif
#endif

/* The segments' constants and sample ranges (eqs. 13, 14, Sec. IV-A).
 *
 * Sample k belongs to the last segment starting at or before t_k = k dt (CasADi's low, numpy's
 * searchsorted right - 1; a zero-length segment gets no sample): segment j holds the samples
 * first[j] .. first[j + 1] - 1. There t_k >= t0 = breaks[j], so the local time s = (t_k - t0) / T
 * is >= 0; s >= 1 only at the segment's end (s grows with k): from sample full[j] on s = 1, before
 * it no clamp is needed. Per segment the ZMP and height steps are computed once. */
PASS void segments(tvdcm_planner* restrict pl, tvdcm_plan_result* restrict plan) {
  const double dt = pl->params[0];
  int j, k, hi = 0;
  for (k = 0; k < N; ++k) plan->t[k] = (double)k * dt;
  pl->first[0] = 0;
  for (j = 0; j < TVDCM_N_SEGMENTS; ++j) {
    const double* col = pl->table + N_ROWS * j;
    const double t0 = col[0], dur = col[1] > 1e-9 ? col[1] : 1e-9, inv = 1.0 / dur;
    struct segment_constants* c = &pl->seg[j];
    int lo = hi;
    c->t0[0] = c->t0[1] = t0; c->dur[0] = c->dur[1] = dur; c->dur2[0] = c->dur2[1] = dur * dur;
    c->p0[0] = c->p0[3] = col[2]; c->p0[1] = c->p0[4] = col[3]; c->p0[2] = c->p0[5] = col[4];
    c->dp[0] = c->dp[3] = col[5] - col[2]; c->dp[1] = c->dp[4] = col[6] - col[3];
    c->dp[2] = c->dp[5] = col[7] - col[4];
    c->z0[0] = c->z0[1] = col[8]; c->dz[0] = c->dz[1] = col[9] - col[8]; c->dz1[0] = c->dz1[1] = c->dz[0] * inv;
    c->kind[0] = c->kind[1] = col[10]; c->step[0] = c->step[1] = col[11];
    if (j == TVDCM_N_SEGMENTS - 1) {
      hi = N;
    } else { /* the first sample at or after the next break; samples below next_break / dt - 1 come before it */
      const double skip = pl->breaks[j + 1] / dt - 1.0;
      if (skip > (double)hi) hi = skip < (double)N ? (int)skip : N;
      while (hi < N && plan->t[hi] < pl->breaks[j + 1]) ++hi;
    }
    pl->first[j + 1] = hi;
    for (k = hi; k > lo && (plan->t[k - 1] - t0) / dur >= 1.0; --k) {}
    pl->full[j] = k;
  }
}

/* One sample at the segment's local time s in [0, 1]: the operations of reference_sample in its
 * order (the same bits: the MPC window amplifies a last-bit change of the reverse-time plan to
 * ~1e-11), except zd, an output only, scaled by 1 / T instead of divided by T. `height` is a literal
 * at the call sites: without a height change (double support) z = z0 and zd = zdd = 0, as
 * reference_sample gives them. The ZMP's z also goes to vrp_rk2[k][2], where the reverse recursion
 * reads it and adds g / lambda (with the MPC the forward pass overwrites the ZMP: the pair version
 * below does not write it). */
static inline void reference_at(tvdcm_plan_result* restrict plan, const struct segment_constants* c, int k, double s,
                                const int height) {
  const double h = s * s * (3.0 - 2.0 * s);  /* zero-velocity Hermite cubic */
  const double zx = c->p0[0] + c->dp[0] * h, zy = c->p0[1] + c->dp[1] * h, zz = c->p0[2] + c->dp[2] * h;
  double z = c->z0[0], zd = 0.0, zdd = 0.0, a2;
  if (height) {  /* zero-velocity, zero-acceleration Hermite quintic */
    z = c->z0[0] + c->dz[0] * (s * (s * s) * (10.0 + s * (-15.0 + 6.0 * s)));
    zd = c->dz1[0] * (s * s * (30.0 + s * (-60.0 + 30.0 * s)));
    zdd = c->dz[0] * (s * (60.0 + s * (-180.0 + 120.0 * s))) / c->dur2[0];
  }
  plan->zmp[k][0] = zx; plan->zmp[k][1] = zy; plan->zmp[k][2] = zz;
#if TVDCM_MPC_HORIZON == 0
  plan->ecmp[k][0] = zx; plan->ecmp[k][1] = zy; plan->ecmp[k][2] = zz;
#endif
  plan->com_height_ref[k][0] = z; plan->com_height_ref[k][1] = zd; plan->com_height_ref[k][2] = zdd;
  a2 = (zdd + TVDCM_GRAVITY) / (z - zz);  /* eq. 13 with the eCMP = ZMP */
  plan->alpha[k] = a2;  /* alpha^2 until the forward pass takes its square root */
  /* the VRP's x, y (eq. 11) of the reverse-time plan (the DCM step copies its rows into the plan's) */
  plan->vrp_rk2[k][0] = zx; plan->vrp_rk2[k][1] = zy; plan->vrp_rk2[k][2] = zz;
  plan->phase[k] = c->kind[0]; plan->step_index[k] = c->step[0];
}

/* Samples k, k + 1 of segment c at local times s (the lanes), both before the segment's end
 * (`height` as in reference_at) or both at it (s = 1, height): reference_at's operations lane by lane
 * (the same bits), two samples' rows of 3 as three pairs of doubles (x0 y0, z0 x1, y1 z1), so that a
 * row pair is three stores. The reverse-time plan's VRP rows get the ZMP's z in their z (reference_at's
 * carrier; the reverse recursion overwrites it). */
static inline void references_pair(tvdcm_plan_result* restrict plan, const struct segment_constants* c, int k, v2 s,
                                   const int height) {
  const v2 h = v2_mul(v2_mul(s, s), v2_sub(v2_dup(3.0), v2_mul(v2_dup(2.0), s)));
  const v2 r0 = v2_add(v2_load(c->p0), v2_mul(v2_load(c->dp), v2_lows(h, h)));
  const v2 r1 = v2_add(v2_load(c->p0 + 2), v2_mul(v2_load(c->dp + 2), h));
  const v2 r2 = v2_add(v2_load(c->p0 + 4), v2_mul(v2_load(c->dp + 4), v2_highs(h, h)));
  const v2 zz = v2_lo_hi(r1, r2);  /* the ZMP's z of both samples */
  v2 z = v2_load(c->z0), zd = v2_dup(0.0), zdd = v2_dup(0.0), a2;
  if (height) {
    const v2 s2 = v2_mul(s, s), dz = v2_load(c->dz);
    z = v2_add(z, v2_mul(dz, v2_mul(v2_mul(s, s2),
                                    v2_add(v2_dup(10.0), v2_mul(s, v2_add(v2_dup(-15.0), v2_mul(v2_dup(6.0), s)))))));
    zd = v2_mul(v2_load(c->dz1),
                v2_mul(s2, v2_add(v2_dup(30.0), v2_mul(s, v2_add(v2_dup(-60.0), v2_mul(v2_dup(30.0), s))))));
    zdd = v2_div(v2_mul(dz, v2_mul(s, v2_add(v2_dup(60.0), v2_mul(s, v2_add(v2_dup(-180.0), v2_mul(v2_dup(120.0), s)))))),
                 v2_load(c->dur2));
  }
#if TVDCM_MPC_HORIZON == 0
  v2_store(plan->zmp[k], r0); v2_store(plan->zmp[k] + 2, r1); v2_store(plan->zmp[k] + 4, r2);
  v2_store(plan->ecmp[k], r0); v2_store(plan->ecmp[k] + 2, r1); v2_store(plan->ecmp[k] + 4, r2);
#endif
  v2_store(plan->com_height_ref[k], v2_lows(z, zd));
  v2_store(plan->com_height_ref[k] + 2, v2_lo_hi(zdd, z));
  v2_store(plan->com_height_ref[k] + 4, v2_highs(zd, zdd));
  a2 = v2_div(v2_add(zdd, v2_dup(TVDCM_GRAVITY)), v2_sub(z, zz));
  v2_store(plan->alpha + k, a2);
  v2_store(plan->vrp_rk2[k], r0); v2_store(plan->vrp_rk2[k] + 2, r1); v2_store(plan->vrp_rk2[k] + 4, r2);
  v2_store(plan->phase + k, v2_load(c->kind)); v2_store(plan->step_index + k, v2_load(c->step));
}

/* Sample k alone, in segment j. */
static inline void reference_one(const tvdcm_planner* restrict pl, tvdcm_plan_result* restrict plan, int k, int j) {
  const struct segment_constants* c = &pl->seg[j];
  if (k >= pl->full[j]) reference_at(plan, c, k, 1.0, 1);
  else if (c->dz[0] != 0.0) reference_at(plan, c, k, (plan->t[k] - c->t0[0]) / c->dur[0], 1);
  else reference_at(plan, c, k, (plan->t[k] - c->t0[0]) / c->dur[0], 0);
}

/* How references_two computes a pair: references_pair at the segment's end, before it with or
 * without a height change, or each sample by reference_one. */
enum { AT_END, HEIGHT, FLAT, APART };

/* The way of samples r - 2, r - 1 and the run of pairs that go the same way, from sample *lo up;
 * *j walks the segments down from the last (segment j holds samples first[j] .. first[j + 1] - 1,
 * see segments()), c is the one of sample r - 1. A pair across a segment or clamp boundary (once or
 * twice per segment) goes apart, a run of one pair. */
static int references_run(const tvdcm_planner* restrict pl, int r, int* j, const struct segment_constants** c,
                          int* lo) {
  int how;
  while (r - 1 < pl->first[*j]) --*j;
  *c = &pl->seg[*j];
  if (r - 1 >= pl->full[*j]) { how = AT_END; *lo = pl->full[*j]; }
  else { how = (*c)->dz[0] != 0.0 ? HEIGHT : FLAT; *lo = pl->first[*j]; }
  if (r - 2 < *lo) { how = APART; *lo = r - 2; }
  return how;
}

/* The references of samples k, k + 1, the way `how` (of references_run) in segment c (j). */
static inline void references_two(const tvdcm_planner* restrict pl, tvdcm_plan_result* restrict plan, int k, int how,
                                  const struct segment_constants* c, int j) {
  if (how == AT_END) {
    references_pair(plan, c, k, v2_dup(1.0), 1);
  } else if (how != APART) {
    const v2 s = v2_div(v2_sub(v2_load(plan->t + k), v2_load(c->t0)), v2_load(c->dur));
    if (how == HEIGHT) references_pair(plan, c, k, s, 1); else references_pair(plan, c, k, s, 0);
  } else {
    reference_one(pl, plan, k + 1, j);
    while (k < pl->first[j]) --j;
    reference_one(pl, plan, k, j);
  }
}

/* The reverse-time omega/DCM recursion from t_f down to t_0 (eqs. 10, 11, 16, 17), the operations
 * of plan_function's reverse step in its order (the same bits, see reference_at), two samples per
 * step.
 *
 * The omega step (heun_omega_reverse) is the latency-bound chain; from omega_k follow
 * omega_dot = omega^2 - alpha^2, b = omega - omega_dot / omega (eq. 10) and the VRP's z (eq. 11),
 * for two samples as the two lanes. The DCM step (heun_affine; x, y, z as lanes of a quad, or x and y
 * as the two lanes and z apart without the quads; its coefficients for two samples as the lanes of a
 * pair) trails it by LAG samples, so its inputs are long done
 * when it needs them and the two chains overlap. The references of two samples LEAD samples ahead
 * (further down) join each step: independent of the chains, they fill the time the latency-bound
 * omega chain leaves (computed a block at a time they would stall it, beyond the out-of-order
 * window). */
/* The DCM and VRP at the sample after the next one computed: x, y and z apart for the pairs; for the
 * quads (-, x, y, z), a row's x, y, z lanes 1-3 of the quad that starts one double before it. Lane 0
 * is the z of the row below: in the VRP a number (that row's references are done), in the DCM rows,
 * written from the last down, a store that the row's own overwrites. */
struct dcm_state {
  v2 xy, vrp_xy;
  double z, vrp_z;
#ifdef TVDCM_V4
  v4 xyz, vrp;
#endif
};

/* DCM and its velocity at sample k from the DCM and VRP at k + 1 (in st): A, c1, b0 (both lanes the
 * same number) as in heun_affine. */
static inline void dcm_sample(tvdcm_plan_result* restrict plan, int k, v2 A, v2 c1, v2 b0, v2 h, struct dcm_state* st) {
  const v2 vxy0 = v2_load(plan->vrp_rk2[k]);
  const double vz0 = plan->vrp_rk2[k][2];
  const v2 xy0 = v2_add(v2_mul(A, st->xy), v2_mul(h, v2_add(v2_mul(c1, st->vrp_xy), v2_mul(b0, vxy0))));
  const double z0 = v2_lo(A) * st->z + v2_lo(h) * (v2_lo(c1) * st->vrp_z + v2_lo(b0) * vz0);
  const v2 dxy = v2_mul(b0, v2_sub(xy0, vxy0));
  const double dz = v2_lo(b0) * (z0 - vz0);
  /* the plan equals the reverse-time plan outside the MPC window (which overwrites 0..N): the DCM, its
   * velocity and the VRP (complete here: the references' x, y, z and the omega step's g / lambda) */
  v2_store(plan->dcm_rk2[k], xy0); plan->dcm_rk2[k][2] = z0;
  v2_store(plan->dcm[k], xy0); plan->dcm[k][2] = z0;
  v2_store(plan->dcm_dot_rk2[k], dxy); plan->dcm_dot_rk2[k][2] = dz;
  v2_store(plan->dcm_dot[k], dxy); plan->dcm_dot[k][2] = dz;
  v2_store(plan->vrp[k], vxy0); plan->vrp[k][2] = vz0;
  st->xy = xy0; st->z = z0; st->vrp_xy = vxy0; st->vrp_z = vz0;
}

#ifdef TVDCM_V4
/* The same with x, y, z as one quad: A, c1, b0, h in coef (every lane the same number). Sample 0's rows
 * start the arrays: it goes lane by lane. */
INLINED static inline void dcm_sample4(tvdcm_plan_result* restrict plan, int k, const v4* restrict coef,
                                       struct dcm_state* st) {
  const v4 v0 = k ? v4_load(plan->vrp_rk2[k] - 1) : (v4){plan->vrp_rk2[0][0], plan->vrp_rk2[0][0], plan->vrp_rk2[0][1], plan->vrp_rk2[0][2]};
  const v4 x0 = coef[0] * st->xyz + coef[3] * (coef[1] * st->vrp + coef[2] * v0), dx = coef[2] * (x0 - v0);
  if (k) {
    v4_store(plan->dcm_rk2[k] - 1, x0); v4_store(plan->dcm[k] - 1, x0);
    v4_store(plan->dcm_dot_rk2[k] - 1, dx); v4_store(plan->dcm_dot[k] - 1, dx); v4_store(plan->vrp[k] - 1, v0);
  } else {
    int i;
    for (i = 0; i < 3; ++i) {
      plan->dcm_rk2[0][i] = plan->dcm[0][i] = x0[i + 1];
      plan->dcm_dot_rk2[0][i] = plan->dcm_dot[0][i] = dx[i + 1];
      plan->vrp[0][i] = v0[i + 1];
    }
  }
  st->xyz = x0; st->vrp = v0;
}
#endif

/* The DCM at samples k and k - 1 (k - 1 alone if `one`): A = ((1 - h b1) - h b0) + h dt b0 b1 and
 * c1 = b1 (1 - dt b0) of both samples as the lanes, b0 = b_{k-1}, b_k and b1 = b_k, b_{k+1}. */
INLINED static inline void dcm_pair(const double* restrict rate, tvdcm_plan_result* restrict plan, int k, v2 h,
                                    v2 dt, v2 hdt, struct dcm_state* st, const int one, const int quad) {
  const v2 b0 = v2_load(rate + k - 1), b1 = v2_load(rate + k), unit = v2_dup(1.0);
  const v2 A = v2_add(v2_sub(v2_sub(unit, v2_mul(h, b1)), v2_mul(h, b0)), v2_mul(hdt, v2_mul(b0, b1)));
  const v2 c1 = v2_mul(b1, v2_sub(unit, v2_mul(dt, b0)));
#ifdef TVDCM_V4
  if (quad) {
    const v4 hi[4] = {v4_shuffle(A, A, 1, 1, 1, 1), v4_shuffle(c1, c1, 1, 1, 1, 1), v4_shuffle(b0, b0, 1, 1, 1, 1),
                      v4_shuffle(h, h, 0, 0, 0, 0)};
    const v4 lo[4] = {v4_shuffle(A, A, 0, 0, 0, 0), v4_shuffle(c1, c1, 0, 0, 0, 0), v4_shuffle(b0, b0, 0, 0, 0, 0),
                      hi[3]};
    if (!one) dcm_sample4(plan, k, hi, st);
    dcm_sample4(plan, k - 1, lo, st);
    return;
  }
#endif
  (void)quad;
  if (!one) dcm_sample(plan, k, v2_highs(A, A), v2_highs(c1, c1), v2_highs(b0, b0), h, st);
  dcm_sample(plan, k - 1, v2_lows(A, A), v2_lows(c1, c1), v2_lows(b0, b0), h, st);
}

/* omega_dot, b, g / lambda and the reverse-time plan's VRP z (the ZMP's z, which the references left
 * there, + g / lambda) at samples k - 1, k (the lanes) from omega there. */
static inline void omega_rates(tvdcm_planner* restrict pl, tvdcm_plan_result* restrict plan, int k, v2 w) {
  const v2 u = v2_mul(w, w), od = v2_sub(u, v2_load(plan->alpha + k - 1));
  const v2 gl = v2_div(v2_dup(TVDCM_GRAVITY), v2_sub(u, od));
  const v2 vz = v2_add(v2_set(plan->vrp_rk2[k - 1][2], plan->vrp_rk2[k][2]), gl);
  v2_store(plan->omega + k - 1, w); v2_store(plan->omega_dot + k - 1, od);
  v2_store(pl->rate + k - 1, v2_sub(w, v2_div(od, w)));
  v2_store_lo(&plan->vrp_rk2[k - 1][2], vz); v2_store_hi(&plan->vrp_rk2[k][2], vz);
}

#define LAG 4   /* even */
#define LEAD 10 /* even */

/* `constant` and `quad` (the DCM step by dcm_sample4) are literals at the call sites (a loop per mode). */
INLINED static inline int reverse_loop(tvdcm_planner* restrict pl, tvdcm_plan_result* restrict plan,
                                      const int constant, const int quad) {
  const double dt = pl->params[0], h = 0.5 * dt, g = TVDCM_GRAVITY;
  const v2 h2 = v2_dup(h), dt2 = v2_dup(dt), hdt2 = v2_dup(h * dt);
  const double* s = pl->state;
  struct dcm_state st;
  double w1, a1, g_constant = 0.0;
  const struct segment_constants* c = pl->seg;
  int k, j, r, seg = TVDCM_N_SEGMENTS - 1, run = N, how = APART;
  /* the references of N - 1 (with the ZMP, for the terminal conditions), then of the LEAD + 2
   * samples below it; r: the lowest sample with references, run: that of the current run */
  reference_one(pl, plan, N - 1, seg);
  for (r = N - 1; r >= 2 && r > N - 3 - LEAD; r -= 2) {
    if (r - 2 < run) how = references_run(pl, r, &seg, &c, &run);
    references_two(pl, plan, r - 2, how, c, seg);
  }
  pl->arg[0] = pl->window; pl->arg[1] = pl->params; pl->arg[2] = pl->constant_omega;
  pl->arg[3] = plan->alpha + N - 1; pl->arg[4] = plan->zmp[N - 1];
  pl->res[0] = pl->state; pl->res[1] = pl->omega0; pl->res[2] = plan->omega + N - 1;
  pl->res[3] = plan->omega_dot + N - 1; pl->res[4] = plan->dcm_rk2[N - 1]; pl->res[5] = plan->vrp_rk2[N - 1];
  pl->res[6] = plan->dcm_dot_rk2[N - 1];
  CALL(tvdcm_terminal); /* omega, omega_dot, DCM, VRP, DCM velocity at t_f */
  memcpy(plan->dcm[N - 1], plan->dcm_rk2[N - 1], sizeof(plan->dcm[0]));
  memcpy(plan->dcm_dot[N - 1], plan->dcm_dot_rk2[N - 1], sizeof(plan->dcm_dot[0]));
  memcpy(plan->vrp[N - 1], plan->vrp_rk2[N - 1], sizeof(plan->vrp[0]));
  w1 = s[0]; a1 = s[1];
  st.xy = v2_set(s[2], s[3]); st.z = s[4];
  st.vrp_xy = v2_load(plan->vrp_rk2[N - 1]); st.vrp_z = plan->vrp_rk2[N - 1][2];
#ifdef TVDCM_V4
  st.xyz = (v4){s[2], s[2], s[3], s[4]};
  st.vrp = (v4){plan->vrp_rk2[N - 1][0], plan->vrp_rk2[N - 1][0], plan->vrp_rk2[N - 1][1], plan->vrp_rk2[N - 1][2]};
#endif
  pl->rate[N - 1] = s[8];
  if (constant) g_constant = g / (w1 * w1);
  /* samples k, k - 1 per step (sample 0 alone if N - 1 is odd); the DCM at j, j - 1 */
  for (k = N - 2, j = N - 2; k >= 0; k -= 2) {
    if (r >= 2) {
      if (r - 2 < run) how = references_run(pl, r, &seg, &c, &run);
      references_two(pl, plan, r - 2, how, c, seg);
      r -= 2;
    } else if (r == 1) {
      while (0 < pl->first[seg]) --seg;
      reference_one(pl, plan, 0, seg);
      r = 0;
    }
    if (constant) {
      int i;
      for (i = k; i >= k - 1 && i >= 0; --i) {
        plan->omega[i] = w1; plan->omega_dot[i] = 0.0; pl->rate[i] = w1;
        plan->vrp_rk2[i][2] += g_constant;
      }
    } else {
      double w0, wp;
      const double a0 = plan->alpha[k];
      wp = w1 * (1.0 - dt * w1) + dt * a1;
      w0 = ((w1 - h * (w1 * w1)) + h * (a1 + a0)) - h * (wp * wp);
      w1 = w0; a1 = a0;
      if (k > 0) {
        const double a00 = plan->alpha[k - 1];
        wp = w1 * (1.0 - dt * w1) + dt * a1;
        w0 = ((w1 - h * (w1 * w1)) + h * (a1 + a00)) - h * (wp * wp);
        omega_rates(pl, plan, k, v2_set(w0, w1));
        w1 = w0; a1 = a00;
      } else { /* sample 0 alone (both lanes) */
        const v2 w = v2_dup(w0), u = v2_mul(w, w), od = v2_sub(u, v2_dup(a0));
        const v2 gl = v2_div(v2_dup(g), v2_sub(u, od));
        plan->omega[0] = w0; v2_store_lo(plan->omega_dot, od); v2_store_lo(pl->rate, v2_sub(w, v2_div(od, w)));
        plan->vrp_rk2[0][2] += v2_lo(gl);
      }
    }
    if (j - 1 >= k - 1 + LAG) {
      dcm_pair(pl->rate, plan, j, h2, dt2, hdt2, &st, 0, quad);
      j -= 2;
    }
  }
  for (; j >= 1; j -= 2) dcm_pair(pl->rate, plan, j, h2, dt2, hdt2, &st, 0, quad);
  if (j == 0) dcm_pair(pl->rate, plan, 1, h2, dt2, hdt2, &st, 1, quad);
  return TVDCM_OK;
}

/* The segments, then from t_f down: the references and the reverse recursion. */
CLONED PASS int references_and_reverse(tvdcm_planner* restrict pl, tvdcm_plan_result* restrict plan) {
  segments(pl, plan);
#ifdef TVDCM_V4
  if (quads()) return pl->constant_omega[0] > 0.5 ? reverse_loop(pl, plan, 1, 1) : reverse_loop(pl, plan, 0, 1);
#endif
  return pl->constant_omega[0] > 0.5 ? reverse_loop(pl, plan, 1, 0) : reverse_loop(pl, plan, 0, 0);
}

/* The MPC window on samples 0..N (eq. 19) overwrites the plan there: the window's ends, the
 * backward Riccati sweep block by block from N down to 0 (gains into pl->gains), the rollout
 * from the measured state block by block writing DCM, velocity and VRP at 1..N. */
PASS int blend(tvdcm_planner* pl, tvdcm_plan_result* plan) {
#if TVDCM_MPC_HORIZON > 0
  int k, k0, hi, lo, len, cur = 0;
  const int m = TVDCM_MPC_HORIZON;
  pl->arg[0] = plan->omega + m; pl->arg[1] = plan->omega_dot + m; pl->arg[2] = plan->dcm_rk2[m];
  pl->arg[3] = plan->dcm_dot_rk2[m]; pl->arg[4] = plan->vrp_rk2[m]; pl->arg[5] = pl->weights;
  pl->arg[6] = plan->omega; pl->arg[7] = plan->omega_dot; pl->arg[8] = plan->dcm_rk2[0];
  pl->arg[9] = plan->dcm_dot_rk2[0]; pl->arg[10] = pl->dcm0; pl->arg[11] = pl->dcm_dot0; pl->arg[12] = pl->from_plan;
  pl->res[0] = pl->mpc_s[0]; pl->res[1] = pl->mpc_x[0]; pl->res[2] = plan->dcm[0]; pl->res[3] = plan->dcm_dot[0];
  pl->res[4] = plan->vrp[0];
  CALL(tvdcm_mpc_ends);
  pl->stage[0] = 0.0; /* the cost of x_0 is irrelevant: it is fixed */
  for (k = 1; k < m; ++k) pl->stage[k] = 1.0;
  for (hi = m; hi > 0; hi = k0, cur = !cur) {
    len = hi >= TVDCM_BLOCK ? TVDCM_BLOCK : 1;
    k0 = hi - len;
    pl->arg[0] = pl->mpc_s[cur]; pl->arg[1] = plan->omega + k0; pl->arg[2] = plan->omega_dot + k0;
    pl->arg[3] = plan->vrp_rk2[k0]; pl->arg[4] = pl->stage + k0; pl->arg[5] = pl->params; pl->arg[6] = pl->weights;
    pl->arg[7] = pl->weights + 1;
    pl->res[0] = pl->mpc_s[!cur]; pl->res[1] = pl->gains + 5 * k0;
    if (len == TVDCM_BLOCK) CALL(TVDCM_MPC_BACKWARD_BLOCK); else CALL(tvdcm_mpc_backward_b1);
  }
  for (lo = 0, cur = 0; lo < m; lo += len, cur = !cur) {
    len = m - lo >= TVDCM_BLOCK ? TVDCM_BLOCK : 1;
    pl->arg[0] = pl->mpc_x[cur]; pl->arg[1] = pl->gains + 5 * lo; pl->arg[2] = plan->omega + lo + 1;
    pl->arg[3] = plan->omega_dot + lo + 1; pl->arg[4] = pl->params;
    pl->res[0] = pl->mpc_x[!cur]; pl->res[1] = plan->dcm[lo + 1]; pl->res[2] = plan->dcm_dot[lo + 1];
    pl->res[3] = plan->vrp[lo + 1];
    if (len == TVDCM_BLOCK) CALL(TVDCM_MPC_FORWARD_BLOCK); else CALL(tvdcm_mpc_forward_b1);
  }
#else
  (void)pl; (void)plan;
#endif
  return TVDCM_OK;
}


/* The outputs at samples k, k + 1 from their CoM (already computed), DCM and omega: the CoM rates,
 * the force (eqs. 7, 9) and, with the MPC, the eCMP (eq. 11) of the blended plan (g / lambda by the
 * reverse recursion's operations); alpha = sqrt(alpha^2) in place. The two samples' x, y, z are three pairs of doubles (x0 y0, z0 x1, y1 z1), each
 * lane doing one coordinate's operations: the z of the force adds g (the other lanes add -0.0 and the
 * eCMP's subtract 0.0, both exact). DCM + CoM + force of both samples join `finite` as s - s (0 for a
 * finite s only). */
static inline v2 outputs_pair(tvdcm_plan_result* restrict plan, int k, v2 mass, v2 finite, int* bad) {
  const v2 w = v2_load(plan->omega + k), lam = v2_sub(v2_mul(w, w), v2_load(plan->omega_dot + k));
  const v2 wl[3] = {v2_lows(w, w), w, v2_highs(w, w)}, ll[3] = {v2_lows(lam, lam), lam, v2_highs(lam, lam)};
  const v2 zero = v2_dup(0.0), gl = v2_div(v2_dup(TVDCM_GRAVITY), lam);
  const v2 lift[3] = {v2_dup(-0.0), v2_set(TVDCM_GRAVITY, -0.0), v2_set(-0.0, TVDCM_GRAVITY)};
  const v2 drop[3] = {zero, v2_lows(gl, zero), v2_highs(zero, gl)};
  v2 sum = zero;
  int i;
  /* alpha > 0, omega > 0 and zdd + g > 0 (the zdd of k and k + 1 from the pairs zdd0 z1 and zd1 zdd1) */
  const v2 a2 = v2_load(plan->alpha + k);
  v2_store(plan->alpha + k, v2_sqrt(a2));
  *bad |= !v2_positive3(a2, w, v2_add(v2_lo_hi(v2_load(plan->com_height_ref[k] + 2),
                        v2_load(plan->com_height_ref[k] + 4)), v2_dup(TVDCM_GRAVITY)));
  for (i = 0; i < 3; ++i) {
    const v2 d = v2_load(plan->dcm[k] + 2 * i), c = v2_load(plan->com[k] + 2 * i), v = v2_load(plan->vrp[k] + 2 * i);
    const v2 acc = v2_mul(ll[i], v2_sub(c, v)), force = v2_mul(mass, v2_add(acc, lift[i]));
    v2_store(plan->com_dot[k] + 2 * i, v2_mul(wl[i], v2_sub(d, c)));
    v2_store(plan->com_ddot[k] + 2 * i, acc);
    v2_store(plan->force[k] + 2 * i, force);
#if TVDCM_MPC_HORIZON > 0
    v2_store(plan->ecmp[k] + 2 * i, v2_sub(v, drop[i]));
    v2_store(plan->zmp[k] + 2 * i, v2_sub(v, drop[i]));
#else
    (void)drop;
#endif
    sum = v2_add(sum, v2_add(v2_add(d, c), force));
  }
  return v2_add(finite, v2_sub(sum, sum));
}

/* The same for sample k alone (x, y as the lanes, z apart). */
static inline v2 outputs_one(tvdcm_plan_result* restrict plan, int k, double mass, v2 finite, int* bad) {
  const double w = plan->omega[k], lam = w * w - plan->omega_dot[k], vz = plan->vrp[k][2];
  const double cz = plan->com[k][2], dz = plan->dcm[k][2];
  const v2 cxy = v2_load(plan->com[k]), dxy = v2_load(plan->dcm[k]), vxy = v2_load(plan->vrp[k]);
  const v2 axy = v2_mul(v2_dup(lam), v2_sub(cxy, vxy)), fxy = v2_mul(v2_dup(mass), axy);
  const double az = lam * (cz - vz), fz = mass * (az + TVDCM_GRAVITY);
  const v2 sum = v2_add(v2_add(v2_add(dxy, cxy), fxy), v2_set((dz + cz) + fz, 0.0));
  const double a2 = plan->alpha[k];
  plan->alpha[k] = sqrt(a2);
  *bad |= !(isgreater(a2, 0.0) & isgreater(w, 0.0) & isgreater(plan->com_height_ref[k][2] + TVDCM_GRAVITY, 0.0));
  v2_store(plan->com_dot[k], v2_mul(v2_dup(w), v2_sub(dxy, cxy))); plan->com_dot[k][2] = w * (dz - cz);
  v2_store(plan->com_ddot[k], axy); plan->com_ddot[k][2] = az;
  v2_store(plan->force[k], fxy); plan->force[k][2] = fz;
#if TVDCM_MPC_HORIZON > 0
  v2_store(plan->ecmp[k], vxy); plan->ecmp[k][2] = vz - TVDCM_GRAVITY / lam;
  v2_store(plan->zmp[k], vxy); plan->zmp[k][2] = plan->ecmp[k][2];
#endif
  return v2_add(finite, v2_sub(sum, sum));
}

#ifdef TVDCM_V4
/* outputs_pair for samples k .. k + 3: their x, y, z as three quads (x0 y0 z0 x1, y1 z1 x2 y2,
 * z2 x3 y3 z3), lane by lane the same operations. The sums that join `finite` are outputs_pair's, pair
 * by pair of samples in its grouping (regrouped from the quads' lanes), so an overflow in one is caught
 * the same way. `good` keeps the lanes of alpha^2 > 0, omega > 0 and zdd + g > 0 (the zdd lanes of the
 * three height rows, in any order). */
INLINED static inline void outputs_quad(tvdcm_plan_result* restrict plan, int k, double m, v4* finite, v4i* good) {
  const double g = TVDCM_GRAVITY;
  const v4 mass = v4_dup(m);
  const v4 w = v4_load(plan->omega + k), lam = w * w - v4_load(plan->omega_dot + k);
  const v4 zero = v4_dup(0.0), gl = v4_dup(g) / lam;
  const v4 wl[3] = {v4_shuffle(w, w, 0, 0, 0, 1), v4_shuffle(w, w, 1, 1, 2, 2), v4_shuffle(w, w, 2, 3, 3, 3)};
  const v4 ll[3] = {v4_shuffle(lam, lam, 0, 0, 0, 1), v4_shuffle(lam, lam, 1, 1, 2, 2),
                    v4_shuffle(lam, lam, 2, 3, 3, 3)};
  const v4 lift[3] = {{-0.0, -0.0, g, -0.0}, {-0.0, g, -0.0, -0.0}, {g, -0.0, -0.0, g}};
  const v4 drop[3] = {v4_shuffle(gl, zero, 4, 4, 0, 4), v4_shuffle(gl, zero, 4, 1, 4, 4),
                      v4_shuffle(gl, zero, 2, 4, 4, 3)};
  const v4 a2 = v4_load(plan->alpha + k), h0 = v4_load(plan->com_height_ref[k]);
  const v4 h1 = v4_load(plan->com_height_ref[k] + 4), h2 = v4_load(plan->com_height_ref[k] + 8);
  const v4 zdd = v4_shuffle(v4_shuffle(h0, h1, 0, 5, 2, 3), h2, 4, 1, 2, 7);
  v4 t[3], sum;
  int i;
  v2_store(plan->alpha + k, v2_sqrt(v2_load(plan->alpha + k)));
  v2_store(plan->alpha + k + 2, v2_sqrt(v2_load(plan->alpha + k + 2)));
  *good &= (a2 > zero) & (w > zero) & (zdd + v4_dup(g) > zero);
  for (i = 0; i < 3; ++i) {
    const v4 d = v4_load(plan->dcm[k] + 4 * i), c = v4_load(plan->com[k] + 4 * i), v = v4_load(plan->vrp[k] + 4 * i);
    const v4 acc = ll[i] * (c - v), force = mass * (acc + lift[i]);
    v4_store(plan->com_dot[k] + 4 * i, wl[i] * (d - c));
    v4_store(plan->com_ddot[k] + 4 * i, acc);
    v4_store(plan->force[k] + 4 * i, force);
#if TVDCM_MPC_HORIZON > 0
    v4_store(plan->ecmp[k] + 4 * i, v - drop[i]);
    v4_store(plan->zmp[k] + 4 * i, v - drop[i]);
#endif
    t[i] = (d + c) + force;
  }
#if TVDCM_MPC_HORIZON == 0
  (void)drop;
#endif
  /* the pairs (x0 y0, x2 y2), (z0 x1, z2 x3), (y1 z1, y3 z3) */
  sum = (v4_shuffle(t[0], t[1], 0, 1, 6, 7) + v4_shuffle(t[0], t[2], 2, 3, 4, 5)) + v4_shuffle(t[1], t[2], 0, 1, 6, 7);
  *finite += sum - sum;
}
#endif

/* CoM by forward RK2 (eq. 7) from com0: x1 = a x0 + beta xi0 + gamma xi1 (heun_affine with
 * b = omega, r = xi: gamma = h omega1, beta = h omega0 (1 - dt omega1), a = (1 - gamma) - beta; x and
 * y as the two lanes and z apart), and the outputs, block by block: the recursion, then the block's
 * outputs two samples at a time. Inadmissible if a DCM, CoM or force is not finite. */
#define BLOCK 64
INLINED static inline int forward_pairs(tvdcm_planner* restrict pl, tvdcm_plan_result* restrict plan) {
  const double dt = pl->params[0], h = 0.5 * dt, mass = pl->params[2];
  v2 cxy = v2_load(pl->com0), dxy = v2_load(plan->dcm[0]), finite = v2_dup(0.0);
  double cz = pl->com0[2], dz = plan->dcm[0][2], g0 = h * plan->omega[0];
  int k, lo, hi, bad = 0;
  memcpy(plan->com[0], pl->com0, sizeof(pl->com0));
  for (lo = 0; lo < N; lo = hi) {
    hi = N - lo > BLOCK ? lo + BLOCK : N;
    for (k = lo; k < hi && k < N - 1; ++k) {
      const double w1 = plan->omega[k + 1], g1 = h * w1;
      const double beta = g0 * (1.0 - dt * w1), a = (1.0 - g1) - beta;
      const v2 dxy1 = v2_load(plan->dcm[k + 1]);
      const double dz1 = plan->dcm[k + 1][2];
      cxy = v2_add(v2_mul(v2_dup(a), cxy), v2_add(v2_mul(v2_dup(beta), dxy), v2_mul(v2_dup(g1), dxy1)));
      cz = a * cz + (beta * dz + g1 * dz1);
      v2_store(plan->com[k + 1], cxy); plan->com[k + 1][2] = cz;
      dxy = dxy1; dz = dz1; g0 = g1;
    }
    for (k = lo; k + 1 < hi; k += 2) finite = outputs_pair(plan, k, v2_dup(mass), finite, &bad);
    if (k < hi) finite = outputs_one(plan, k, mass, finite, &bad);
  }
  return bad || !(v2_lo(finite) == 0.0 && v2_hi(finite) == 0.0) ? TVDCM_ERR_INADMISSIBLE : TVDCM_OK;
}

#ifdef TVDCM_V4
/* The same with x, y, z as lanes 0-2 of the quad that starts at the row (lane 3, the next row's x,
 * goes along, a number, and its store is overwritten by the next row's, but for the last row's), and
 * AHEAD samples behind the recursion the outputs four samples at a time (two, one at the end), so that
 * the latency-bound recursion and the throughput-bound outputs overlap (the SSE2 pairs run slower so:
 * the block loop above keeps them). */
#define AHEAD 8
INLINED static inline int forward_quads(tvdcm_planner* restrict pl, tvdcm_plan_result* restrict plan) {
  const double dt = pl->params[0], h = 0.5 * dt, mass = pl->params[2];
  v4 cq = {pl->com0[0], pl->com0[1], pl->com0[2], pl->com0[2]}, dq = v4_load(plan->dcm[0]), finite4 = v4_dup(0.0);
  v4i good = ~(v4i){0, 0, 0, 0};
  v2 finite = v2_dup(0.0);
  double g0 = h * plan->omega[0];
  int k = 0, c, i, bad = 0;
  memcpy(plan->com[0], pl->com0, sizeof(pl->com0));
  for (c = 0; c < N - 1; ++c) { /* the CoM at c + 1 */
    const double w1 = plan->omega[c + 1], g1 = h * w1;
    const double beta = g0 * (1.0 - dt * w1), a = (1.0 - g1) - beta;
    const v4 d1 = c + 2 < N ? v4_load(plan->dcm[c + 1])
                            : (v4){plan->dcm[c + 1][0], plan->dcm[c + 1][1], plan->dcm[c + 1][2], plan->dcm[c + 1][2]};
    cq = v4_dup(a) * cq + (v4_dup(beta) * dq + v4_dup(g1) * d1);
    if (c + 2 < N) v4_store(plan->com[c + 1], cq);
    else { plan->com[c + 1][0] = cq[0]; plan->com[c + 1][1] = cq[1]; plan->com[c + 1][2] = cq[2]; }
    dq = d1; g0 = g1;
    if (c + 1 == k + AHEAD + 3) { /* the outputs of k .. k + 3 */
      outputs_quad(plan, k, mass, &finite4, &good);
      k += 4;
    }
  }
  for (; k + 1 < N; k += 2) finite = outputs_pair(plan, k, v2_dup(mass), finite, &bad);
  if (k < N) finite = outputs_one(plan, k, mass, finite, &bad);
  for (i = 0; i < 4; ++i) bad |= !good[i] || finite4[i] != 0.0;
  return bad || !(v2_lo(finite) == 0.0 && v2_hi(finite) == 0.0) ? TVDCM_ERR_INADMISSIBLE : TVDCM_OK;
}
#endif

CLONED PASS int forward(tvdcm_planner* restrict pl, tvdcm_plan_result* restrict plan) {
#ifdef TVDCM_V4
  if (quads()) return forward_quads(pl, plan);
#endif
  return forward_pairs(pl, plan);
}

/* Every stage on the packed inputs already in pl, then the admissibility check. */
static int run(tvdcm_planner* pl, tvdcm_plan_result* plan) {
  int status;
  pl->arg[0] = pl->window; pl->arg[1] = pl->params;
  pl->res[0] = pl->table; pl->res[1] = pl->breaks;
  CALL(tvdcm_segments);
  plan->duration[0] = pl->breaks[TVDCM_N_SEGMENTS];
  if ((status = references_and_reverse(pl, plan)) != TVDCM_OK || (status = blend(pl, plan)) != TVDCM_OK
      || (status = forward(pl, plan)) != TVDCM_OK)
    return status;
  return TVDCM_OK;
}

int tvdcm_planner_plan(tvdcm_planner* pl, const tvdcm_request* r, tvdcm_plan_result* plan) {
  int status;
  if (!pl || !r || !plan) return TVDCM_ERR_NULL;
  status = pack(pl, r);
  if (status != TVDCM_OK) return status;
  return run(pl, plan);
}

int tvdcm_planner_plan_packed(tvdcm_planner* pl, const double* in, tvdcm_plan_result* plan) {
  int status;
  if (!pl || !in || !plan) return TVDCM_ERR_NULL;
  memcpy(pl->window, in, sizeof(pl->window)); in += WINDOW_SIZE;
  memcpy(pl->params, in, sizeof(pl->params)); in += 5;
  memcpy(pl->com0, in, sizeof(pl->com0)); in += 3;
  pl->constant_omega[0] = *in++ > 0.5 ? 1.0 : 0.0;
  memcpy(pl->dcm0, in, sizeof(pl->dcm0)); in += 3;
  memcpy(pl->dcm_dot0, in, sizeof(pl->dcm_dot0)); in += 3;
  pl->from_plan[0] = *in++ > 0.5 ? 1.0 : 0.0;
  memcpy(pl->weights, in, sizeof(pl->weights));
  if ((status = check(pl)) != TVDCM_OK) return status;
  return run(pl, plan);
}
