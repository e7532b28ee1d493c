/*
 * main.c - example: read a plan request from a text file, plan, write the plan as text.
 *
 *   tvdcm_plan REQUEST.txt [PLAN.txt]     plan (default output: stdout)
 *   tvdcm_plan REQUEST.txt --bench REPS   time REPS plans; prints one JSON line (microseconds)
 *
 * Request file: one "key values..." line per field, '#' starts a comment (see request.txt). Every
 * key once, with exactly its count of finite numbers (nothing else on the line):
 *   initial_left x y z yaw | initial_right x y z yaw | sole heel toe width
 *   final_ds_duration s | final_hold s | dt s | com_height m | mass kg | zmp ds_end ss_end
 *   constant_omega 0|1 | com0 x y z | mpc q r f_pos f_vel
 *   step side x y z yaw ds ss      (exactly TVDCM_N_STEPS lines, in order; side: left|right)
 * Optional: dcm0 x y z and dcm_dot0 x y z (both or neither; without them the MPC window starts on
 * the plan itself); moment tau_x tau_y (desired moments about the CoM [N m], eq. 14: none, or one
 * line per sample of the plan, in order).
 * Plan file: a '#' header naming the columns, then one line per sample.
 * Exit status: 0 planned; 2 a malformed request (file:line: key: reason) or one the library
 * refuses (its status); 1 an inadmissible plan (its status and first sample) or no memory.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "tvdcm_planner.h"

#define LINE_MAX_BYTES 1024

/* The keys of a request file, their number of values and whether a request needs them. */
enum { K_LEFT, K_RIGHT, K_SOLE, K_FINAL_DS, K_HOLD, K_DT, K_HEIGHT, K_MASS, K_ZMP, K_CONSTANT, K_COM0, K_MPC,
       K_DCM0, K_DCM_DOT0, K_STEP, K_MOMENT, N_KEYS };
static const struct { const char* name; int count, required; } KEYS[N_KEYS] = {
  {"initial_left", 4, 1}, {"initial_right", 4, 1}, {"sole", 3, 1}, {"final_ds_duration", 1, 1},
  {"final_hold", 1, 1}, {"dt", 1, 1}, {"com_height", 1, 1}, {"mass", 1, 1}, {"zmp", 2, 1},
  {"constant_omega", 1, 1}, {"com0", 3, 1}, {"mpc", 4, 1}, {"dcm0", 3, 0}, {"dcm_dot0", 3, 0},
  {"step", 7, 0}, {"moment", 2, 0}};

struct reader {
  const char* path;
  int line;
};

static int fail(const struct reader* in, const char* key, const char* reason) {
  if (key) fprintf(stderr, "%s:%d: %s: %s\n", in->path, in->line, key, reason);
  else fprintf(stderr, "%s:%d: %s\n", in->path, in->line, reason);
  return 0;
}

/* One line into buf (without its newline): 1 read, 0 end of file, -1 refused (a byte that is not
 * printable ASCII, tab or carriage return, or a line longer than the buffer). */
static int read_line(FILE* f, char* buf, size_t size, struct reader* in) {
  size_t used = 0;
  int c = getc(f);
  if (c == EOF) return 0;
  ++in->line;
  for (; c != EOF && c != '\n'; c = getc(f)) {
    if ((c < 0x20 && c != '\t' && c != '\r') || c > 0x7e) {
      char reason[64];
      snprintf(reason, sizeof reason, "byte 0x%02x is not text", (unsigned)c);
      return fail(in, NULL, reason) - 1;
    }
    if (used + 1 >= size) return fail(in, NULL, "line too long") - 1;
    buf[used++] = (char)c;
  }
  buf[used] = '\0';
  return 1;
}

/* The next whitespace-separated token of *s (NULL at the end), terminated in place. */
static char* token(char** s) {
  char* start = *s + strspn(*s, " \t\r");
  char* end;
  if (!*start) return NULL;
  end = start + strcspn(start, " \t\r");
  *s = *end ? end + 1 : end;
  *end = '\0';
  return start;
}

/* A finite number that is the whole token. */
static int number(const char* tok, double* out) {
  char* end;
  errno = 0;
  *out = strtod(tok, &end);
  return end != tok && *end == '\0' && isfinite(*out);
}

/* The values of key k from the rest of the line: its count of finite numbers and nothing else
 * (for a step its side first; for constant_omega the token 0 or 1). */
static int values(char* rest, int k, double* v, int* side, const struct reader* in) {
  const char* key = KEYS[k].name;
  char* tok;
  int i = 0;
  char reason[96];
  if (k == K_STEP) {
    tok = token(&rest);
    if (!tok || (strcmp(tok, "left") && strcmp(tok, "right"))) return fail(in, key, "the side must be left or right");
    *side = strcmp(tok, "left") ? TVDCM_RIGHT : TVDCM_LEFT;
    i = 1;
  }
  for (; i < KEYS[k].count; ++i) {
    tok = token(&rest);
    if (!tok) {
      snprintf(reason, sizeof reason, "expects %d values, got %d", KEYS[k].count, i);
      return fail(in, key, reason);
    }
    if (k == K_CONSTANT) {
      if (strcmp(tok, "0") && strcmp(tok, "1")) return fail(in, key, "must be 0 or 1");
      v[i] = tok[0] == '1';
    } else if (!number(tok, &v[i])) {
      snprintf(reason, sizeof reason, "'%.40s' is not a finite number", tok);
      return fail(in, key, reason);
    }
  }
  if (token(&rest)) {
    snprintf(reason, sizeof reason, "expects %d values, got more", KEYS[k].count);
    return fail(in, key, reason);
  }
  return 1;
}

static void put_pose(tvdcm_pose* p, const double* v) {
  p->x = v[0]; p->y = v[1]; p->z = v[2]; p->yaw = v[3];
}

/* Store the values of key k in the request (steps and moments in their order). */
static int store(tvdcm_request* r, int k, const double* v, int side, int* steps, const struct reader* in) {
  switch (k) {
    case K_LEFT: put_pose(&r->initial_left, v); break;
    case K_RIGHT: put_pose(&r->initial_right, v); break;
    case K_SOLE: r->sole_heel = v[0]; r->sole_toe = v[1]; r->sole_width = v[2]; break;
    case K_FINAL_DS: r->final_ds_duration = v[0]; break;
    case K_HOLD: r->final_hold = v[0]; break;
    case K_DT: r->dt = v[0]; break;
    case K_HEIGHT: r->com_height = v[0]; break;
    case K_MASS: r->mass = v[0]; break;
    case K_ZMP: r->zmp_ds_end = v[0]; r->zmp_ss_end = v[1]; break;
    case K_CONSTANT: r->constant_omega = v[0] != 0.0; break;
    case K_COM0: memcpy(r->com0, v, sizeof r->com0); break;
    case K_MPC: r->mpc_q = v[0]; r->mpc_r = v[1]; r->mpc_f_pos = v[2]; r->mpc_f_vel = v[3]; break;
    case K_DCM0: memcpy(r->dcm0, v, sizeof r->dcm0); r->dcm0_from_plan = 0; break;
    case K_DCM_DOT0: memcpy(r->dcm_dot0, v, sizeof r->dcm_dot0); break;
    case K_STEP:
      if (*steps >= TVDCM_N_STEPS) return fail(in, "step", "more steps than this planner's TVDCM_N_STEPS");
      r->steps[*steps].side = side;
      put_pose(&r->steps[*steps].pose, v + 1);
      r->steps[*steps].ds_duration = v[5]; r->steps[*steps].ss_duration = v[6];
      ++*steps;
      break;
    default: /* K_MOMENT */
      if (r->n_moments >= TVDCM_CAPACITY) return fail(in, "moment", "more lines than this planner's TVDCM_CAPACITY");
      r->moments[r->n_moments][0] = v[0]; r->moments[r->n_moments][1] = v[1];
      ++r->n_moments;
  }
  return 1;
}

/* Every key present once (steps: TVDCM_N_STEPS), dcm0 and dcm_dot0 together. */
static int complete(const int* seen, int steps, struct reader* in) {
  int k;
  char reason[96];
  in->line = 0;
  for (k = 0; k < N_KEYS; ++k)
    if (KEYS[k].required && !seen[k]) {
      fprintf(stderr, "%s: missing key '%s'\n", in->path, KEYS[k].name);
      return 0;
    }
  if (seen[K_DCM0] != seen[K_DCM_DOT0]) {
    fprintf(stderr, "%s: dcm0 and dcm_dot0 go together: give both or neither\n", in->path);
    return 0;
  }
  if (steps != TVDCM_N_STEPS) {
    snprintf(reason, sizeof reason, "%d step lines, this planner takes %d", steps, TVDCM_N_STEPS);
    fprintf(stderr, "%s: %s\n", in->path, reason);
    return 0;
  }
  return 1;
}

static int parse(FILE* f, tvdcm_request* r, struct reader* in) {
  char line[LINE_MAX_BYTES];
  int seen[N_KEYS] = {0}, steps = 0, got, k, side = TVDCM_LEFT;
  double v[8];
  while ((got = read_line(f, line, sizeof line, in)) > 0) {
    char *rest = line, *key, *hash = strchr(line, '#');
    if (hash) *hash = '\0';
    if (!(key = token(&rest))) continue;
    for (k = 0; k < N_KEYS && strcmp(key, KEYS[k].name); ++k) {}
    if (k == N_KEYS) {
      char reason[96];
      snprintf(reason, sizeof reason, "unknown key '%.40s'", key);
      return fail(in, NULL, reason);
    }
    if (seen[k] && k != K_STEP && k != K_MOMENT) return fail(in, KEYS[k].name, "given twice");
    seen[k] = 1;
    if (!values(rest, k, v, &side, in) || !store(r, k, v, side, &steps, in)) return 0;
  }
  return got == 0 && complete(seen, steps, in);
}

static int read_request(const char* path, tvdcm_request* r) {
  struct reader in;
  int ok;
  FILE* f = fopen(path, "rb");
  if (!f) { fprintf(stderr, "tvdcm_plan: cannot open %s\n", path); return 0; }
  in.path = path;
  in.line = 0;
  tvdcm_request_defaults(r);
  ok = parse(f, r, &in);
  fclose(f);
  return ok;
}

static void write_plan(FILE* f, const tvdcm_plan_result* p) {
  static const char* const vec[] = {"zmp", "ecmp", "vrp", "dcm", "dcm_dot", "com", "com_dot", "com_ddot",
                                    "force", "com_height_ref", "dcm_rk2", "dcm_dot_rk2", "vrp_rk2"};
  const double (*cols[13])[3];
  const int n = (int)p->n_samples[0];
  int k, j, i;
  cols[0] = p->zmp; cols[1] = p->ecmp; cols[2] = p->vrp; cols[3] = p->dcm; cols[4] = p->dcm_dot; cols[5] = p->com;
  cols[6] = p->com_dot; cols[7] = p->com_ddot; cols[8] = p->force; cols[9] = p->com_height_ref;
  cols[10] = p->dcm_rk2; cols[11] = p->dcm_dot_rk2; cols[12] = p->vrp_rk2;
  fprintf(f, "# t omega omega_dot alpha phase step_index");
  for (j = 0; j < 13; ++j) fprintf(f, " %s_0 %s_1 %s_2", vec[j], vec[j], vec[j]);
  fprintf(f, "\n");
  for (k = 0; k < n; ++k) {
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

static int bench(tvdcm_planner* planner, const tvdcm_request* request, tvdcm_plan_result* plan, const char* arg) {
  char* end;
  long reps = strtol(arg, &end, 10), r;
  double* times;
  if (end == arg || *end || reps < 1 || reps > 100000000L) { fprintf(stderr, "tvdcm_plan: bad REPS '%s'\n", arg); return 2; }
  times = malloc(sizeof(double) * (size_t)reps);
  if (!times) { fprintf(stderr, "tvdcm_plan: out of memory\n"); return 1; }
  for (r = 0; r < reps; ++r) {
    double t0 = now();
    tvdcm_planner_plan(planner, request, plan);
    times[r] = now() - t0;
  }
  qsort(times, (size_t)reps, sizeof(double), by_value);
  printf("{\"reps\": %ld, \"min_us\": %.3f, \"median_us\": %.3f, \"p90_us\": %.3f, \"max_us\": %.3f, "
         "\"samples\": %d, \"capacity\": %d, \"mpc_horizon\": %d, \"steps\": %d}\n", reps, 1e6 * times[0],
         1e6 * times[reps / 2], 1e6 * times[(9 * reps) / 10], 1e6 * times[reps - 1], (int)plan->n_samples[0],
         TVDCM_CAPACITY, TVDCM_MPC_HORIZON, TVDCM_N_STEPS);
  free(times);
  return 0;
}

int main(int argc, char** argv) {
  static tvdcm_request request;  /* large: kept off the stack */
  static tvdcm_plan_result plan;
  tvdcm_planner* planner;
  int status, code = 0;
  if (argc < 2 || argc > 4 || (argc == 4 && strcmp(argv[2], "--bench"))) {
    fprintf(stderr, "usage: %s REQUEST.txt [PLAN.txt | --bench REPS]\n", argv[0]);
    return 2;
  }
  if (!read_request(argv[1], &request)) return 2;
  planner = tvdcm_planner_create();
  if (!planner) { fprintf(stderr, "tvdcm_plan: out of memory\n"); return 1; }
  status = tvdcm_planner_plan(planner, &request, &plan);
  if (status != TVDCM_OK) {
    fprintf(stderr, "tvdcm_plan: %s (status %d, %s %d)\n", tvdcm_status_string(status), status,
            status < 0 ? "packed index" : "sample", tvdcm_planner_error_index(planner));
    code = status < 0 ? 2 : 1;
  } else if (argc == 4) {
    code = bench(planner, &request, &plan, argv[3]);
  } else {
    FILE* out = argc == 3 ? fopen(argv[2], "w") : stdout;
    if (!out) { fprintf(stderr, "tvdcm_plan: cannot write %s\n", argv[2]); code = 1; }
    else {
      write_plan(out, &plan);
      if (out != stdout) fclose(out);
    }
  }
  tvdcm_planner_destroy(planner);
  return code;
}
