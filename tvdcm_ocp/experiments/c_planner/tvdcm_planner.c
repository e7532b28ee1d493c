/* tvdcm_planner.c - wrapper around the CasADi-generated kernel tvdcm_plan() (see the header). */
#include "tvdcm_planner.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "tvdcm_kernel.h"

#define WINDOW_SIZE (13 + 7 * TVDCM_N_STEPS)
#define N_INPUTS 8
#define N_OUTPUTS 20

struct tvdcm_planner {
  const casadi_real* arg[TVDCM_KERNEL_SZ_ARG];
  casadi_real* res[TVDCM_KERNEL_SZ_RES];
  casadi_int iw[TVDCM_KERNEL_SZ_IW + 1];
  double window[WINDOW_SIZE];
  double params[5];
  double com0[3], constant_omega[1], dcm0[3], dcm_dot0[3], from_plan[1], weights[4];
  casadi_real w[TVDCM_KERNEL_SZ_W + 1]; /* the kernel's work array */
};

size_t tvdcm_planner_workspace_bytes(void) { return sizeof(struct tvdcm_planner); }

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

/* Pack the request in the kernel's input layout (tvdcm_ocp.planning.references_casadi) and check it. */
static int pack(tvdcm_planner* pl, const tvdcm_request* r) {
  int i;
  double duration = 0.0;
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
    if (!(s->ds_duration > 0.0) || !(s->ss_duration > 0.0)) return TVDCM_ERR_DURATION;
    duration += s->ds_duration + s->ss_duration;
  }
  pl->params[0] = r->dt; pl->params[1] = r->com_height; pl->params[2] = r->mass;
  pl->params[3] = r->zmp_ds_end; pl->params[4] = r->zmp_ss_end;
  memcpy(pl->com0, r->com0, sizeof(pl->com0));
  memcpy(pl->dcm0, r->dcm0, sizeof(pl->dcm0));
  memcpy(pl->dcm_dot0, r->dcm_dot0, sizeof(pl->dcm_dot0));
  pl->constant_omega[0] = r->constant_omega ? 1.0 : 0.0;
  pl->from_plan[0] = r->dcm0_from_plan ? 1.0 : 0.0;
  pl->weights[0] = r->mpc_q; pl->weights[1] = r->mpc_r; pl->weights[2] = r->mpc_f_pos; pl->weights[3] = r->mpc_f_vel;
  if (!all_finite(pl->window, WINDOW_SIZE) || !all_finite(pl->params, 5) || !all_finite(pl->com0, 3)
      || !all_finite(pl->dcm0, 3) || !all_finite(pl->dcm_dot0, 3) || !all_finite(pl->weights, 4))
    return TVDCM_ERR_NOT_FINITE;
  if (!(r->final_ds_duration > 0.0) || !(r->final_hold >= 0.0) || !(r->dt > 0.0) || !(r->com_height > 0.0)
      || !(r->mass > 0.0) || !(r->sole_heel > 0.0) || !(r->sole_toe > 0.0) || !(r->sole_width > 0.0)
      || !(r->mpc_r > 0.0) || r->mpc_q < 0.0 || r->mpc_f_pos < 0.0 || r->mpc_f_vel < 0.0)
    return TVDCM_ERR_DURATION;
  duration += r->final_ds_duration; /* summed in the order of FootstepPlan.duration */
  duration += r->final_hold;
  if ((long)floor(duration / r->dt + 1e-9) + 1 != TVDCM_N_SAMPLES) return TVDCM_ERR_SAMPLES;
  return TVDCM_OK;
}

int tvdcm_planner_plan(tvdcm_planner* pl, const tvdcm_request* r, tvdcm_plan_result* plan) {
  int status, k;
  if (!pl || !r || !plan) return TVDCM_ERR_NULL;
  status = pack(pl, r);
  if (status != TVDCM_OK) return status;
  pl->arg[0] = pl->window; pl->arg[1] = pl->params; pl->arg[2] = pl->com0; pl->arg[3] = pl->constant_omega;
  pl->arg[4] = pl->dcm0; pl->arg[5] = pl->dcm_dot0; pl->arg[6] = pl->from_plan; pl->arg[7] = pl->weights;
  /* CasADi's column-major (3, n) outputs are [k][3] row-major arrays: written in place. */
  pl->res[0] = plan->t; pl->res[1] = plan->omega; pl->res[2] = plan->omega_dot; pl->res[3] = plan->alpha;
  pl->res[4] = &plan->zmp[0][0]; pl->res[5] = &plan->ecmp[0][0]; pl->res[6] = &plan->vrp[0][0];
  pl->res[7] = &plan->dcm[0][0]; pl->res[8] = &plan->dcm_dot[0][0]; pl->res[9] = &plan->com[0][0];
  pl->res[10] = &plan->com_dot[0][0]; pl->res[11] = &plan->com_ddot[0][0]; pl->res[12] = &plan->force[0][0];
  pl->res[13] = &plan->com_height_ref[0][0]; pl->res[14] = plan->phase; pl->res[15] = plan->step_index;
  pl->res[16] = plan->duration; pl->res[17] = &plan->dcm_rk2[0][0]; pl->res[18] = &plan->dcm_dot_rk2[0][0];
  pl->res[19] = &plan->vrp_rk2[0][0];
  if (tvdcm_plan(pl->arg, pl->res, pl->iw, pl->w, 0)) return TVDCM_ERR_KERNEL;
  for (k = 0; k < TVDCM_N_SAMPLES; ++k) {
    if (!(plan->alpha[k] > 0.0) || !(plan->omega[k] > 0.0) || !(plan->com_height_ref[k][2] + TVDCM_GRAVITY > 0.0)
        || !isfinite(plan->dcm[k][0] + plan->dcm[k][1]
        + plan->dcm[k][2] + plan->com[k][0] + plan->com[k][1] + plan->com[k][2] + plan->force[k][2]))
      return TVDCM_ERR_INADMISSIBLE;
  }
  return TVDCM_OK;
}
