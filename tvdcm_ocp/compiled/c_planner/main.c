/*
 * main.c - example: read a plan request from a text file, plan, write the plan as text.
 *
 *   tvdcm_plan REQUEST.txt [PLAN.txt]     plan (default output: stdout)
 *   tvdcm_plan REQUEST.txt --bench REPS   time REPS plans; prints one JSON line (microseconds)
 *
 * Request file: one "key values..." line per field, '#' starts a comment (see request.txt):
 *   initial_left x y z yaw | initial_right x y z yaw | sole heel toe width
 *   final_ds_duration s | final_hold s | dt s | com_height m | mass kg | zmp ds_end ss_end
 *   constant_omega 0|1 | com0 x y z | dcm0 x y z | dcm_dot0 x y z | mpc q r f_pos f_vel
 *   step side x y z yaw ds ss      (exactly TVDCM_N_STEPS lines, in order; side: left|right)
 * Without dcm0/dcm_dot0 lines the MPC window starts on the plan itself.
 * Plan file: a '#' header naming the columns, then one line per sample.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "tvdcm_planner.h"

static int read_numbers(const char* line, double* out, int n) {
  int i, used;
  for (i = 0; i < n; ++i) {
    if (sscanf(line, "%lf%n", &out[i], &used) != 1) return 0;
    line += used;
  }
  return 1;
}

static int read_request(const char* path, tvdcm_request* r) {
  char line[512], key[64];
  int steps = 0, lineno = 0, used, ok;
  double v[8];
  FILE* f = fopen(path, "r");
  if (!f) { fprintf(stderr, "tvdcm_plan: cannot open %s\n", path); return 0; }
  tvdcm_request_defaults(r);
  while (fgets(line, sizeof line, f)) {
    char* hash = strchr(line, '#');
    const char* rest;
    ++lineno;
    if (hash) *hash = '\0';
    if (sscanf(line, "%63s%n", key, &used) != 1) continue;
    rest = line + used;
    ok = 1;
    if (!strcmp(key, "initial_left") || !strcmp(key, "initial_right")) {
      tvdcm_pose* p = key[8] == 'l' ? &r->initial_left : &r->initial_right;
      ok = read_numbers(rest, v, 4);
      p->x = v[0]; p->y = v[1]; p->z = v[2]; p->yaw = v[3];
    } else if (!strcmp(key, "sole")) {
      ok = read_numbers(rest, v, 3); r->sole_heel = v[0]; r->sole_toe = v[1]; r->sole_width = v[2];
    } else if (!strcmp(key, "final_ds_duration")) { ok = read_numbers(rest, &r->final_ds_duration, 1);
    } else if (!strcmp(key, "final_hold")) { ok = read_numbers(rest, &r->final_hold, 1);
    } else if (!strcmp(key, "dt")) { ok = read_numbers(rest, &r->dt, 1);
    } else if (!strcmp(key, "com_height")) { ok = read_numbers(rest, &r->com_height, 1);
    } else if (!strcmp(key, "mass")) { ok = read_numbers(rest, &r->mass, 1);
    } else if (!strcmp(key, "zmp")) { ok = read_numbers(rest, v, 2); r->zmp_ds_end = v[0]; r->zmp_ss_end = v[1];
    } else if (!strcmp(key, "constant_omega")) { ok = read_numbers(rest, v, 1); r->constant_omega = v[0] != 0.0;
    } else if (!strcmp(key, "com0")) { ok = read_numbers(rest, r->com0, 3);
    } else if (!strcmp(key, "dcm0")) { ok = read_numbers(rest, r->dcm0, 3); r->dcm0_from_plan = 0;
    } else if (!strcmp(key, "dcm_dot0")) { ok = read_numbers(rest, r->dcm_dot0, 3);
    } else if (!strcmp(key, "mpc")) {
      ok = read_numbers(rest, v, 4); r->mpc_q = v[0]; r->mpc_r = v[1]; r->mpc_f_pos = v[2]; r->mpc_f_vel = v[3];
    } else if (!strcmp(key, "step")) {
      char side[16];
      if (steps >= TVDCM_N_STEPS) { fprintf(stderr, "%s:%d: more than %d steps\n", path, lineno, TVDCM_N_STEPS); fclose(f); return 0; }
      ok = sscanf(rest, "%15s%n", side, &used) == 1 && read_numbers(rest + used, v, 6);
      if (ok && strcmp(side, "left") && strcmp(side, "right")) ok = 0;
      if (ok) {
        tvdcm_step* s = &r->steps[steps++];
        s->side = strcmp(side, "left") ? TVDCM_RIGHT : TVDCM_LEFT;
        s->pose.x = v[0]; s->pose.y = v[1]; s->pose.z = v[2]; s->pose.yaw = v[3];
        s->ds_duration = v[4]; s->ss_duration = v[5];
      }
    } else {
      fprintf(stderr, "%s:%d: unknown key '%s'\n", path, lineno, key); fclose(f); return 0;
    }
    if (!ok) { fprintf(stderr, "%s:%d: cannot read '%s'\n", path, lineno, key); fclose(f); return 0; }
  }
  fclose(f);
  if (steps != TVDCM_N_STEPS) { fprintf(stderr, "%s: %d steps, this planner takes %d\n", path, steps, TVDCM_N_STEPS); return 0; }
  return 1;
}

static void write_plan(FILE* f, const tvdcm_plan_result* p) {
  static const char* const vec[] = {"zmp", "ecmp", "vrp", "dcm", "dcm_dot", "com", "com_dot", "com_ddot",
                                    "force", "com_height_ref", "dcm_rk2", "dcm_dot_rk2", "vrp_rk2"};
  const double (*cols[13])[3];
  int k, j, i;
  cols[0] = p->zmp; cols[1] = p->ecmp; cols[2] = p->vrp; cols[3] = p->dcm; cols[4] = p->dcm_dot; cols[5] = p->com;
  cols[6] = p->com_dot; cols[7] = p->com_ddot; cols[8] = p->force; cols[9] = p->com_height_ref;
  cols[10] = p->dcm_rk2; cols[11] = p->dcm_dot_rk2; cols[12] = p->vrp_rk2;
  fprintf(f, "# t omega omega_dot alpha phase step_index");
  for (j = 0; j < 13; ++j) fprintf(f, " %s_0 %s_1 %s_2", vec[j], vec[j], vec[j]);
  fprintf(f, "\n");
  for (k = 0; k < TVDCM_N_SAMPLES; ++k) {
    fprintf(f, "%.17g %.17g %.17g %.17g %.17g %.17g", p->t[k], p->omega[k], p->omega_dot[k], p->alpha[k],
            p->phase[k], p->step_index[k]);
    for (j = 0; j < 13; ++j)
      for (i = 0; i < 3; ++i) fprintf(f, " %.17g", cols[j][k][i]);
    fprintf(f, "\n");
  }
}

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int by_value(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}

int main(int argc, char** argv) {
  static tvdcm_request request;  /* large: kept off the stack */
  static tvdcm_plan_result plan;
  tvdcm_planner* planner;
  int status;
  if (argc < 2) {
    fprintf(stderr, "usage: %s REQUEST.txt [PLAN.txt | --bench REPS]\n", argv[0]);
    return 2;
  }
  if (!read_request(argv[1], &request)) return 2;
  planner = tvdcm_planner_create();
  if (!planner) { fprintf(stderr, "tvdcm_plan: out of memory\n"); return 1; }
  status = tvdcm_planner_plan(planner, &request, &plan);
  if (status != TVDCM_OK) {
    fprintf(stderr, "tvdcm_plan: %s (status %d)\n", tvdcm_status_string(status), status);
    tvdcm_planner_destroy(planner);
    return status < 0 ? 2 : 1;
  }
  if (argc >= 4 && !strcmp(argv[2], "--bench")) {
    int reps = atoi(argv[3]), r;
    double* times = malloc(sizeof(double) * (size_t)(reps > 0 ? reps : 1));
    if (!times || reps < 1) { fprintf(stderr, "tvdcm_plan: bad REPS\n"); return 2; }
    for (r = 0; r < reps; ++r) {
      double t0 = now();
      tvdcm_planner_plan(planner, &request, &plan);
      times[r] = now() - t0;
    }
    qsort(times, (size_t)reps, sizeof(double), by_value);
    printf("{\"reps\": %d, \"min_us\": %.3f, \"median_us\": %.3f, \"p90_us\": %.3f, \"max_us\": %.3f, "
           "\"samples\": %d, \"mpc_horizon\": %d, \"steps\": %d}\n", reps, 1e6 * times[0], 1e6 * times[reps / 2],
           1e6 * times[(9 * reps) / 10], 1e6 * times[reps - 1], TVDCM_N_SAMPLES, TVDCM_MPC_HORIZON, TVDCM_N_STEPS);
    free(times);
  } else {
    FILE* out = argc >= 3 ? fopen(argv[2], "w") : stdout;
    if (!out) { fprintf(stderr, "tvdcm_plan: cannot write %s\n", argv[2]); return 1; }
    write_plan(out, &plan);
    if (out != stdout) fclose(out);
  }
  tvdcm_planner_destroy(planner);
  return 0;
}
