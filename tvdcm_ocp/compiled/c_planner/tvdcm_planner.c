/* tvdcm_planner.c - API and driver of the CasADi-generated planner stages (see the header).
 *
 * The stages (tvdcm_kernel.c, tvdcm_ocp.planning.pipeline_casadi.c_stages) compute blocks of
 * TVDCM_BLOCK samples; this driver walks the grid and hands each stage pointers into the
 * caller's plan arrays, so every number is written once where the caller reads it:
 *   1. segment table of the footstep window;
 *   2. references of the last sample and the terminal conditions at t_f;
 *   3. references and the reverse-time omega/DCM recursion, block by block from t_f down to 0
 *      (the segment of each t_k found by a walk down the breaks);
 *   4. the MPC window (if TVDCM_MPC_HORIZON > 0) overwrites samples 0..N of DCM, velocity, VRP;
 *   5. the forward CoM recursion with the per-sample CoM rates, force (and eCMP with the MPC).
 * Latency-bound recursions and throughput-bound per-sample arithmetic share each block. */
#include "tvdcm_planner.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "tvdcm_kernel.h"

#define WINDOW_SIZE (13 + 7 * TVDCM_N_STEPS)
#define N_ROWS 12 /* rows of a segment column */
#define N TVDCM_N_SAMPLES

struct tvdcm_planner {
  const casadi_real* arg[TVDCM_KERNEL_SZ_ARG];
  casadi_real* res[TVDCM_KERNEL_SZ_RES];
  casadi_int iw[TVDCM_KERNEL_SZ_IW + 1];
  double window[WINDOW_SIZE];
  double params[5];
  double com0[3], constant_omega[1], dcm0[3], dcm_dot0[3], from_plan[1], weights[4];
  double table[N_ROWS * TVDCM_N_SEGMENTS], breaks[TVDCM_N_SEGMENTS + 1];
  double alpha2[1];                   /* alpha^2 at t_f [1/s^2] */
  double state[2][9], omega0[1];      /* reverse-recursion state (double buffered) */
  double com_state[2][7];             /* forward CoM recursion state */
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

/* The segment of t: the last one starting at or before t (CasADi's low, numpy's searchsorted
 * right - 1), walking down from *seg: the reverse recursion visits the samples backwards. */
static const double* segment(const tvdcm_planner* pl, double t, int* seg) {
  while (*seg > 0 && t < pl->breaks[*seg]) --*seg;
  return pl->table + N_ROWS * *seg;
}

/* The references of the last sample, the terminal conditions at t_f, then the references and
 * the reverse-time omega/DCM recursion block by block from t_f down to t_0. */
static int reverse(tvdcm_planner* pl, tvdcm_plan_result* plan) {
  int k, k0, i, len, r, hi = N - 1, cur = 0, seg = TVDCM_N_SEGMENTS - 1;
  const double dt = pl->params[0];
  for (k = 0; k < N; ++k) plan->t[k] = (double)k * dt;
  pl->arg[0] = segment(pl, plan->t[N - 1], &seg); pl->arg[1] = plan->t + N - 1;
  r = 0;
  pl->res[r++] = plan->zmp[N - 1];
#if TVDCM_MPC_HORIZON == 0
  pl->res[r++] = plan->ecmp[N - 1];
#endif
  pl->res[r++] = plan->com_height_ref[N - 1]; pl->res[r++] = plan->alpha + N - 1; pl->res[r++] = pl->alpha2;
  pl->res[r++] = plan->phase + N - 1; pl->res[r++] = plan->step_index + N - 1;
  CALL(tvdcm_references_b1);
  pl->arg[0] = pl->window; pl->arg[1] = pl->params; pl->arg[2] = pl->constant_omega;
  pl->arg[3] = pl->alpha2; pl->arg[4] = plan->zmp[N - 1];
  pl->res[0] = pl->state[0]; pl->res[1] = pl->omega0; pl->res[2] = plan->omega + N - 1;
  pl->res[3] = plan->omega_dot + N - 1; pl->res[4] = plan->dcm_rk2[N - 1]; pl->res[5] = plan->vrp_rk2[N - 1];
  pl->res[6] = plan->dcm_dot_rk2[N - 1];
  CALL(tvdcm_terminal);
  memcpy(plan->dcm[N - 1], plan->dcm_rk2[N - 1], sizeof(plan->dcm[0]));
  memcpy(plan->vrp[N - 1], plan->vrp_rk2[N - 1], sizeof(plan->vrp[0]));
  memcpy(plan->dcm_dot[N - 1], plan->dcm_dot_rk2[N - 1], sizeof(plan->dcm_dot[0]));
  for (; hi > 0; hi = k0, cur = !cur) {
    len = hi >= TVDCM_BLOCK ? TVDCM_BLOCK : 1;
    k0 = hi - len;
    pl->arg[0] = pl->state[cur];
    if (plan->t[k0] >= pl->breaks[seg]) { /* the whole block in the current segment (the usual case) */
      const double* column = pl->table + N_ROWS * seg;
      for (i = 0; i < len; ++i) pl->arg[1 + i] = column;
    } else {
      for (i = len - 1; i >= 0; --i) pl->arg[1 + i] = segment(pl, plan->t[k0 + i], &seg);
    }
    pl->arg[1 + len] = plan->t + k0; pl->arg[2 + len] = pl->params; pl->arg[3 + len] = pl->constant_omega;
    pl->arg[4 + len] = pl->omega0;
    r = 0;
    pl->res[r++] = pl->state[!cur];
    pl->res[r++] = plan->zmp[k0];
#if TVDCM_MPC_HORIZON == 0
    pl->res[r++] = plan->ecmp[k0];
#endif
    pl->res[r++] = plan->com_height_ref[k0]; pl->res[r++] = plan->alpha + k0; pl->res[r++] = plan->phase + k0;
    pl->res[r++] = plan->step_index + k0; pl->res[r++] = plan->omega + k0; pl->res[r++] = plan->omega_dot + k0;
    pl->res[r++] = plan->dcm_rk2[k0]; pl->res[r++] = plan->vrp_rk2[k0]; pl->res[r++] = plan->dcm_dot_rk2[k0];
    pl->res[r++] = plan->dcm[k0]; pl->res[r++] = plan->dcm_dot[k0]; pl->res[r++] = plan->vrp[k0];
    if (pl->constant_omega[0] > 0.5) {
      if (len == TVDCM_BLOCK) CALL(TVDCM_REVERSE_CONSTANT_BLOCK); else CALL(tvdcm_reverse_constant_b1);
    } else {
      if (len == TVDCM_BLOCK) CALL(TVDCM_REVERSE_BLOCK); else CALL(tvdcm_reverse_b1);
    }
  }
  return TVDCM_OK;
}

/* The MPC window on samples 0..N (eq. 19) overwrites the plan there: the window's ends, the
 * backward Riccati sweep block by block from N down to 0 (gains into pl->gains), the rollout
 * from the measured state block by block writing DCM, velocity and VRP at 1..N. */
static int blend(tvdcm_planner* pl, tvdcm_plan_result* plan) {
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

static void output_results(tvdcm_planner* pl, tvdcm_plan_result* plan, int k, int r) {
#if TVDCM_MPC_HORIZON > 0
  pl->res[r++] = plan->ecmp[k];
  pl->res[r++] = plan->zmp[k];
#endif
  pl->res[r++] = plan->com_dot[k]; pl->res[r++] = plan->com_ddot[k]; pl->res[r++] = plan->force[k];
}

/* CoM by forward RK2 (eq. 7) from com0 and, in the same blocks, the per-sample CoM rates, force
 * (and eCMP with the MPC) of eqs. 7, 9, 11; the last sample's outputs alone. */
static int forward(tvdcm_planner* pl, tvdcm_plan_result* plan) {
  int lo, len, cur = 0;
  memcpy(plan->com[0], pl->com0, sizeof(pl->com0));
  memcpy(pl->com_state[0], pl->com0, sizeof(pl->com0));
  memcpy(pl->com_state[0] + 3, plan->dcm[0], sizeof(plan->dcm[0]));
  pl->com_state[0][6] = plan->omega[0];
  for (lo = 0; lo < N - 1; lo += len, cur = !cur) {
    len = N - 1 - lo >= TVDCM_BLOCK ? TVDCM_BLOCK : 1;
    pl->arg[0] = pl->com_state[cur]; pl->arg[1] = plan->omega + lo + 1; pl->arg[2] = plan->dcm[lo + 1];
    pl->arg[3] = plan->vrp[lo]; pl->arg[4] = plan->dcm[lo]; pl->arg[5] = plan->omega + lo;
    pl->arg[6] = plan->omega_dot + lo; pl->arg[7] = pl->params; pl->arg[8] = pl->params + 2;
    pl->res[0] = pl->com_state[!cur]; pl->res[1] = plan->com[lo + 1];
    output_results(pl, plan, lo, 2);
    if (len == TVDCM_BLOCK) CALL(TVDCM_FORWARD_BLOCK); else CALL(tvdcm_forward_b1);
  }
  pl->arg[0] = plan->vrp[N - 1]; pl->arg[1] = plan->dcm[N - 1]; pl->arg[2] = plan->com[N - 1];
  pl->arg[3] = plan->omega + N - 1; pl->arg[4] = plan->omega_dot + N - 1; pl->arg[5] = pl->params + 2;
  output_results(pl, plan, N - 1, 0);
  CALL(tvdcm_outputs_b1);
  return TVDCM_OK;
}

/* Every stage on the packed inputs already in pl, then the admissibility check. */
static int run(tvdcm_planner* pl, tvdcm_plan_result* plan) {
  int status, k;
  pl->arg[0] = pl->window; pl->arg[1] = pl->params;
  pl->res[0] = pl->table; pl->res[1] = pl->breaks;
  CALL(tvdcm_segments);
  plan->duration[0] = pl->breaks[TVDCM_N_SEGMENTS];
  if ((status = reverse(pl, plan)) != TVDCM_OK || (status = blend(pl, plan)) != TVDCM_OK
      || (status = forward(pl, plan)) != TVDCM_OK)
    return status;
  for (k = 0; k < TVDCM_N_SAMPLES; ++k) {
    if (!(plan->alpha[k] > 0.0) || !(plan->omega[k] > 0.0) || !(plan->com_height_ref[k][2] + TVDCM_GRAVITY > 0.0)
        || !isfinite(plan->dcm[k][0] + plan->dcm[k][1]
        + plan->dcm[k][2] + plan->com[k][0] + plan->com[k][1] + plan->com[k][2] + plan->force[k][2]))
      return TVDCM_ERR_INADMISSIBLE;
  }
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
