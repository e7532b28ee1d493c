/* tvdcm_planner.c - API and driver of the planner (see the header).
 *
 * Loops, pointers and memory only. Every number of the plan comes from a CasADi Function generated
 * to C (tvdcm_stages.h: tvdcm_ocp.planning.pipeline_casadi.c_stages, built from the per-sample
 * Functions the Python planner maps and iterates), static inline in this translation unit so that
 * the compiler inlines them into these loops:
 *   1. tvdcm_segments: the segment table, breaks and the sample count n of the request;
 *   2. k = 0 .. n - 1: tvdcm_reference (tvdcm_reference_moments with desired moments) in the
 *      sample's segment (the first whose end lies after t_k: the stage says when t_k lies past its
 *      segment's end);
 *   3. tvdcm_terminal at t_f, then from t_f down, block by block, tvdcm_reverse_b*: omega and the
 *      DCM by reverse-time RK2 (eqs. 10, 11, 16, 17);
 *   4. with an MPC window (TVDCM_MPC_HORIZON > 0): its ends, the backward Riccati sweep and the
 *      rollout (eq. 19), overwriting samples 0..N of the DCM, its velocity and the VRP;
 *   5. from 0 up, block by block, tvdcm_forward_b*: the CoM by forward RK2 (eq. 7) and the outputs.
 * Passes 2, 3 and 5 give each sample a status code (0: admissible); the first sample that is not
 * fails the plan with its code. Requests are validated before any of it (check()).
 */
#include "tvdcm_planner.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "tvdcm_stages.h"

#define WINDOW_SIZE (13 + 7 * TVDCM_N_STEPS)
#define CAP TVDCM_CAPACITY
#define N_ROWS TVDCM_SEGMENT_ROWS /* rows of a segment column */
#define MIN_SAMPLES (TVDCM_MPC_HORIZON + 1 > 3 ? TVDCM_MPC_HORIZON + 1 : 3)
/* offsets into the packed request (see the header) */
#define PARAMS WINDOW_SIZE
#define COM0 (WINDOW_SIZE + 5)
#define CONSTANT (WINDOW_SIZE + 8)
#define DCM0 (WINDOW_SIZE + 9)
#define DCM_DOT0 (WINDOW_SIZE + 12)
#define FROM_PLAN (WINDOW_SIZE + 15)
#define WEIGHTS (WINDOW_SIZE + 16)

struct tvdcm_planner {
  double in[TVDCM_PACKED_SIZE];       /* the packed request */
  const double* moments;              /* (tau_x, tau_y) per sample, NULL: none */
  double table[N_ROWS * TVDCM_N_SEGMENTS], breaks[TVDCM_N_SEGMENTS + 1], samples[1], next[1];
  double alpha2[CAP], code[CAP];      /* alpha^2 (eq. 13); each sample's status code */
  double state[2][9], omega0[1], com_state[2][7]; /* recursion states (double buffered) */
#if TVDCM_MPC_HORIZON > 0
  double ref_zmp[CAP][3], ref_ecmp[CAP][3]; /* the references (the plan's are the blended ones) */
  double mpc_s[2][9], mpc_x[2][6];    /* Riccati (P, p) and rollout states (double buffered) */
  double gains[5 * TVDCM_MPC_HORIZON], stage[TVDCM_MPC_HORIZON]; /* K_k, k_k; stage flags */
#endif
  int n, error_index;
  casadi_int iw[TVDCM_STAGES_SZ_IW + 1];
  casadi_real w[TVDCM_STAGES_SZ_W + 1]; /* the stages' work array */
};

/* A stage call: its arguments and results as pointers, in the order of its inputs and outputs. */
#define ARGS(...) const casadi_real* arg[TVDCM_STAGES_SZ_ARG] = {__VA_ARGS__}
#define RESULTS(...) casadi_real* res[TVDCM_STAGES_SZ_RES] = {__VA_ARGS__}
#define RUN(f) do { if (f(arg, res, pl->iw, pl->w, 0)) return TVDCM_ERR_KERNEL; } while (0)

/* Where the references' ZMP and eCMP go: with an MPC window the plan's are the blended ones. */
#if TVDCM_MPC_HORIZON > 0
#define REF_ZMP(k) pl->ref_zmp[k]
#define REF_ECMP(k) pl->ref_ecmp[k]
#else
#define REF_ZMP(k) plan->zmp[k]
#define REF_ECMP(k) plan->ecmp[k]
#endif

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

int tvdcm_planner_error_index(const tvdcm_planner* planner) { return planner ? planner->error_index : -1; }

const char* tvdcm_status_string(int status) {
  switch (status) {
    case TVDCM_OK: return "ok";
    case TVDCM_ERR_NULL: return "NULL argument";
    case TVDCM_ERR_NOT_FINITE: return "request contains a non-finite number";
    case TVDCM_ERR_DURATION: return "a duration, dt, sole size, com_height, mass or MPC weight is out of range "
                                    "(> 0; final_hold, mpc q, f_pos, f_vel >= 0)";
    case TVDCM_ERR_SIDE: return "a step side is neither left (0) nor right (1)";
    case TVDCM_ERR_SAMPLES: return "the request's durations and dt give a sample count outside "
                                   "[max(3, TVDCM_MPC_HORIZON + 1), TVDCM_CAPACITY]";
    case TVDCM_ERR_FLAG: return "constant_omega or dcm0_from_plan is neither 0 nor 1";
    case TVDCM_ERR_MOMENTS: return "n_moments is neither 0 nor the plan's sample count";
    case TVDCM_ERR_KERNEL: return "a generated stage failed";
    case TVDCM_ERR_INADMISSIBLE: return "inadmissible plan: a DCM, CoM or force is not finite";
    case TVDCM_ERR_COM_BELOW_ECMP: return "inadmissible plan: the CoM height is not above the eCMP (alpha^2 <= 0)";
    case TVDCM_ERR_FREE_FALL: return "inadmissible plan: the CoM descends faster than free fall (zdd <= -g); "
                                     "lengthen the single support or lower the step";
    case TVDCM_ERR_OMEGA: return "inadmissible plan: the reverse-time omega integration left omega > 0; reduce dt";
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

static int refuse(tvdcm_planner* pl, int index, int status) {
  pl->error_index = index;
  return status;
}

/* Every number of the request before any arithmetic: finite, in range, flags and sides 0 or 1. */
static int check(tvdcm_planner* pl, const double* moments, int n_moments) {
  static const int positive[] = {8, 9, 10, 11, PARAMS, PARAMS + 1, PARAMS + 2, WEIGHTS + 1};
  static const int non_negative[] = {12, WEIGHTS, WEIGHTS + 2, WEIGHTS + 3};
  const double* in = pl->in;
  int i;
  for (i = 0; i < TVDCM_PACKED_SIZE; ++i) if (!isfinite(in[i])) return refuse(pl, i, TVDCM_ERR_NOT_FINITE);
  if (n_moments < 0 || n_moments > CAP) return refuse(pl, -1, TVDCM_ERR_MOMENTS);
  if (n_moments > 0 && !moments) return refuse(pl, -1, TVDCM_ERR_NULL);
  for (i = 0; i < 2 * n_moments; ++i)
    if (!isfinite(moments[i])) return refuse(pl, TVDCM_PACKED_SIZE + i, TVDCM_ERR_NOT_FINITE);
  for (i = 0; i < TVDCM_N_STEPS; ++i) {
    const int o = 13 + 7 * i;
    if (in[o] != 0.0 && in[o] != 1.0) return refuse(pl, o, TVDCM_ERR_SIDE);
    if (!(in[o + 5] > 0.0)) return refuse(pl, o + 5, TVDCM_ERR_DURATION);
    if (!(in[o + 6] > 0.0)) return refuse(pl, o + 6, TVDCM_ERR_DURATION);
  }
  for (i = 0; i < (int)(sizeof positive / sizeof positive[0]); ++i)
    if (!(in[positive[i]] > 0.0)) return refuse(pl, positive[i], TVDCM_ERR_DURATION);
  for (i = 0; i < (int)(sizeof non_negative / sizeof non_negative[0]); ++i)
    if (!(in[non_negative[i]] >= 0.0)) return refuse(pl, non_negative[i], TVDCM_ERR_DURATION);
  if (in[CONSTANT] != 0.0 && in[CONSTANT] != 1.0) return refuse(pl, CONSTANT, TVDCM_ERR_FLAG);
  if (in[FROM_PLAN] != 0.0 && in[FROM_PLAN] != 1.0) return refuse(pl, FROM_PLAN, TVDCM_ERR_FLAG);
  pl->moments = n_moments > 0 ? moments : NULL;
  return TVDCM_OK;
}

/* The first sample of 0 .. n - 1 whose code is not 0: its code, else TVDCM_OK. */
static int first_code(tvdcm_planner* pl) {
  int k;
  for (k = 0; k < pl->n; ++k)
    if (pl->code[k] != 0.0) return refuse(pl, k, (int)pl->code[k]);
  return TVDCM_OK;
}

/* The segment table and the sample count, which must lie in [MIN_SAMPLES, CAP] (compared as a
 * double: an infinite or huge count is refused before it becomes an int). */
static int segments(tvdcm_planner* pl, tvdcm_plan_result* plan, int n_moments) {
  ARGS(pl->in, pl->in + PARAMS);
  RESULTS(pl->table, pl->breaks, pl->samples);
  RUN(tvdcm_segments);
  if (!(pl->samples[0] >= (double)MIN_SAMPLES && pl->samples[0] <= (double)CAP))
    return refuse(pl, PARAMS, TVDCM_ERR_SAMPLES);
  pl->n = (int)pl->samples[0];
  if (n_moments != 0 && n_moments != pl->n) return refuse(pl, -1, TVDCM_ERR_MOMENTS);
  plan->n_samples[0] = pl->samples[0];
  plan->duration[0] = pl->breaks[TVDCM_N_SEGMENTS];
  return TVDCM_OK;
}

/* The references of every sample, segment by segment: sample k's is the first segment (from the
 * previous sample's) that does not end at or before t_k (the last one takes the rest). Without
 * desired moments the stage without eq. 14's offset (its numbers for zero moments). */
#define REFERENCES_LOOP(stage, MOMENTS)                                                                      \
  for (k = 0; k < pl->n; ++k) {                                                                              \
    const double index = (double)k;                                                                          \
    for (;;) {                                                                                               \
      ARGS(pl->table + N_ROWS * j, &index, pl->in + PARAMS, MOMENTS);                                        \
      RESULTS(plan->t + k, REF_ZMP(k), REF_ECMP(k), plan->com_height_ref[k], pl->alpha2 + k, plan->alpha + k, \
              plan->phase + k, plan->step_index + k, pl->next, pl->code + k);                                \
      RUN(stage);                                                                                            \
      if (pl->next[0] == 0.0 || j == TVDCM_N_SEGMENTS - 1) break;                                            \
      ++j;                                                                                                   \
    }                                                                                                        \
  }

static int references(tvdcm_planner* pl, tvdcm_plan_result* plan) {
  static const double no_moments[2] = {0.0, 0.0};
  int k, j = 0;
  if (pl->moments) {
    REFERENCES_LOOP(tvdcm_reference_moments, pl->moments + 2 * k)
  } else {
    REFERENCES_LOOP(tvdcm_reference, no_moments)
  }
  return first_code(pl);
}

/* The conditions at t_f, then omega and the DCM from t_f down, TVDCM_BLOCK samples per call (the
 * remainder one by one); the plan's DCM, velocity and VRP and the reverse-time plan's alike. */
static int reverse(tvdcm_planner* pl, tvdcm_plan_result* plan) {
  const int n = pl->n;
  int hi, k0, cur = 0;
  {
    ARGS(pl->in, pl->in + PARAMS, pl->in + CONSTANT, pl->alpha2 + n - 1, REF_ECMP(n - 1));
    RESULTS(pl->state[0], pl->omega0, plan->omega + n - 1, plan->omega_dot + n - 1, plan->dcm_rk2[n - 1],
            plan->vrp_rk2[n - 1], plan->dcm_dot_rk2[n - 1]);
    RUN(tvdcm_terminal);
  }
  memcpy(plan->dcm[n - 1], plan->dcm_rk2[n - 1], sizeof(plan->dcm[0]));
  memcpy(plan->dcm_dot[n - 1], plan->dcm_dot_rk2[n - 1], sizeof(plan->dcm_dot[0]));
  memcpy(plan->vrp[n - 1], plan->vrp_rk2[n - 1], sizeof(plan->vrp[0]));
  for (hi = n - 1; hi > 0; hi = k0, cur = !cur) {
    const int len = hi >= TVDCM_BLOCK ? TVDCM_BLOCK : 1;
    ARGS(pl->state[cur], REF_ECMP(hi - len), pl->alpha2 + hi - len, pl->in + PARAMS, pl->in + CONSTANT, pl->omega0);
    RESULTS(pl->state[!cur], plan->omega + hi - len, plan->omega_dot + hi - len, plan->dcm[hi - len],
            plan->vrp[hi - len], plan->dcm_dot[hi - len], plan->dcm_rk2[hi - len], plan->vrp_rk2[hi - len],
            plan->dcm_dot_rk2[hi - len], pl->code + hi - len);
    k0 = hi - len;
    if (len == TVDCM_BLOCK) RUN(TVDCM_REVERSE_BLOCK); else RUN(tvdcm_reverse_b1);
  }
  return first_code(pl);
}

#if TVDCM_MPC_HORIZON > 0
/* The MPC window on samples 0..N (eq. 19): its ends, the backward Riccati sweep from N down to 0
 * (gains into pl->gains), the rollout from the measured state writing DCM, velocity and VRP. */
static int blend(tvdcm_planner* pl, tvdcm_plan_result* plan) {
  const int m = TVDCM_MPC_HORIZON;
  int k, hi, lo, len, cur = 0;
  {
    ARGS(plan->omega + m, plan->omega_dot + m, plan->dcm_rk2[m], plan->dcm_dot_rk2[m], plan->vrp_rk2[m],
         pl->in + WEIGHTS, plan->omega, plan->omega_dot, plan->dcm_rk2[0], plan->dcm_dot_rk2[0], pl->in + DCM0,
         pl->in + DCM_DOT0, pl->in + FROM_PLAN);
    RESULTS(pl->mpc_s[0], pl->mpc_x[0], plan->dcm[0], plan->dcm_dot[0], plan->vrp[0]);
    RUN(tvdcm_mpc_ends);
  }
  pl->stage[0] = 0.0; /* the cost of x_0 is irrelevant: it is fixed */
  for (k = 1; k < m; ++k) pl->stage[k] = 1.0;
  for (hi = m; hi > 0; hi -= len, cur = !cur) {
    len = hi >= TVDCM_BLOCK ? TVDCM_BLOCK : 1;
    {
      ARGS(pl->mpc_s[cur], plan->omega + hi - len, plan->omega_dot + hi - len, plan->vrp_rk2[hi - len],
           pl->stage + hi - len, pl->in + PARAMS, pl->in + WEIGHTS, pl->in + WEIGHTS + 1);
      RESULTS(pl->mpc_s[!cur], pl->gains + 5 * (hi - len));
      if (len == TVDCM_BLOCK) RUN(TVDCM_MPC_BACKWARD_BLOCK); else RUN(tvdcm_mpc_backward_b1);
    }
  }
  for (lo = 0, cur = 0; lo < m; lo += len, cur = !cur) {
    len = m - lo >= TVDCM_BLOCK ? TVDCM_BLOCK : 1;
    {
      ARGS(pl->mpc_x[cur], pl->gains + 5 * lo, plan->omega + lo + 1, plan->omega_dot + lo + 1, pl->in + PARAMS);
      RESULTS(pl->mpc_x[!cur], plan->dcm[lo + 1], plan->dcm_dot[lo + 1], plan->vrp[lo + 1]);
      if (len == TVDCM_BLOCK) RUN(TVDCM_MPC_FORWARD_BLOCK); else RUN(tvdcm_mpc_forward_b1);
    }
  }
  return TVDCM_OK;
}
#define BLENDED_OUTPUTS(k) plan->ecmp[k], plan->zmp[k],
#define REFERENCES(k) pl->ref_zmp[k], pl->ref_ecmp[k],
#else
#define BLENDED_OUTPUTS(k)
#define REFERENCES(k)
#endif

/* The CoM from com0 up, TVDCM_BLOCK samples per call (the remainder one by one), with the outputs
 * of the samples it leaves behind; the last sample's outputs alone. */
static int forward(tvdcm_planner* pl, tvdcm_plan_result* plan) {
  const int n = pl->n;
  int lo, len, cur = 0;
  memcpy(plan->com[0], pl->in + COM0, sizeof(plan->com[0]));
  memcpy(pl->com_state[0], pl->in + COM0, 3 * sizeof(double));
  memcpy(pl->com_state[0] + 3, plan->dcm[0], 3 * sizeof(double));
  pl->com_state[0][6] = plan->omega[0];
  for (lo = 0; lo < n - 1; lo += len, cur = !cur) {
    len = n - 1 - lo >= TVDCM_BLOCK ? TVDCM_BLOCK : 1;
    {
      ARGS(pl->com_state[cur], plan->omega + lo + 1, plan->dcm[lo + 1], plan->vrp[lo], plan->dcm[lo], plan->omega + lo,
           plan->omega_dot + lo, REFERENCES(lo) pl->in + PARAMS, pl->in + PARAMS + 2);
      RESULTS(pl->com_state[!cur], plan->com[lo + 1], BLENDED_OUTPUTS(lo) plan->com_dot[lo], plan->com_ddot[lo],
              plan->force[lo], pl->code + lo);
      if (len == TVDCM_BLOCK) RUN(TVDCM_FORWARD_BLOCK); else RUN(tvdcm_forward_b1);
    }
  }
  {
    ARGS(plan->vrp[n - 1], plan->dcm[n - 1], plan->com[n - 1], plan->omega + n - 1, plan->omega_dot + n - 1,
         REFERENCES(n - 1) pl->in + PARAMS + 2);
    RESULTS(BLENDED_OUTPUTS(n - 1) plan->com_dot[n - 1], plan->com_ddot[n - 1], plan->force[n - 1], pl->code + n - 1);
    RUN(tvdcm_outputs_b1);
  }
  return first_code(pl);
}

/* Every pass on the checked request in pl. */
static int run(tvdcm_planner* pl, tvdcm_plan_result* plan, int n_moments) {
  int status;
  if ((status = segments(pl, plan, n_moments)) != TVDCM_OK || (status = references(pl, plan)) != TVDCM_OK
      || (status = reverse(pl, plan)) != TVDCM_OK)
    return status;
#if TVDCM_MPC_HORIZON > 0
  if ((status = blend(pl, plan)) != TVDCM_OK) return status;
#endif
  return forward(pl, plan);
}

static void put_pose(double* out, const tvdcm_pose* p) {
  out[0] = p->x; out[1] = p->y; out[2] = p->z; out[3] = p->yaw;
}

int tvdcm_planner_plan(tvdcm_planner* pl, const tvdcm_request* r, tvdcm_plan_result* plan) {
  double* in;
  int i, status;
  if (!pl || !r || !plan) return pl ? refuse(pl, -1, TVDCM_ERR_NULL) : TVDCM_ERR_NULL;
  in = pl->in;
  put_pose(in + 0, &r->initial_left);
  put_pose(in + 4, &r->initial_right);
  in[8] = r->sole_heel; in[9] = r->sole_toe; in[10] = r->sole_width;
  in[11] = r->final_ds_duration; in[12] = r->final_hold;
  for (i = 0; i < TVDCM_N_STEPS; ++i) {
    const tvdcm_step* s = &r->steps[i];
    double* o = in + 13 + 7 * i;
    o[0] = s->side == TVDCM_LEFT ? 0.0 : s->side == TVDCM_RIGHT ? 1.0 : -1.0; /* -1: refused by check() */
    put_pose(o + 1, &s->pose);
    o[5] = s->ds_duration; o[6] = s->ss_duration;
  }
  in[PARAMS] = r->dt; in[PARAMS + 1] = r->com_height; in[PARAMS + 2] = r->mass;
  in[PARAMS + 3] = r->zmp_ds_end; in[PARAMS + 4] = r->zmp_ss_end;
  memcpy(in + COM0, r->com0, sizeof(r->com0));
  in[CONSTANT] = r->constant_omega == 0 ? 0.0 : r->constant_omega == 1 ? 1.0 : -1.0;
  memcpy(in + DCM0, r->dcm0, sizeof(r->dcm0));
  memcpy(in + DCM_DOT0, r->dcm_dot0, sizeof(r->dcm_dot0));
  in[FROM_PLAN] = r->dcm0_from_plan == 0 ? 0.0 : r->dcm0_from_plan == 1 ? 1.0 : -1.0;
  in[WEIGHTS] = r->mpc_q; in[WEIGHTS + 1] = r->mpc_r; in[WEIGHTS + 2] = r->mpc_f_pos; in[WEIGHTS + 3] = r->mpc_f_vel;
  if ((status = check(pl, r->moments[0], r->n_moments)) != TVDCM_OK) return status;
  return run(pl, plan, r->n_moments);
}

int tvdcm_planner_plan_packed(tvdcm_planner* pl, const double* packed, const double* moments, int n_moments,
                              tvdcm_plan_result* plan) {
  int status;
  if (!pl || !packed || !plan) return pl ? refuse(pl, -1, TVDCM_ERR_NULL) : TVDCM_ERR_NULL;
  memcpy(pl->in, packed, sizeof(pl->in));
  if ((status = check(pl, moments, n_moments)) != TVDCM_OK) return status;
  return run(pl, plan, n_moments);
}
