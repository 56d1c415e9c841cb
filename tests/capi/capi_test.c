/* Tests of the C ABI, written in C99 against include/angioforce/angioforce.h only: conventions,
 * bad inputs (NULL handles and pointers, wrong sizes, bad scenarios, use after destroy), the
 * simulation's results, and the host-driven haptic session's safety. Exit status 0 = pass. */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "angioforce/angioforce.h"

static int g_failures = 0;
static int g_checks = 0;

#define CHECK(cond)                                                            \
  do {                                                                         \
    ++g_checks;                                                                \
    if (!(cond)) {                                                             \
      ++g_failures;                                                            \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
    }                                                                          \
  } while (0)

/* status equals `want` and the last error contains `text` */
#define CHECK_ERR(call, want, text)                                                                \
  do {                                                                                             \
    int rc_ = (call);                                                                              \
    ++g_checks;                                                                                    \
    if (rc_ != (want) || strstr(af_last_error(), (text)) == NULL) {                                \
      ++g_failures;                                                                                \
      fprintf(stderr, "%s:%d: %s returned %s (want %s), message \"%s\" (want \"%s\")\n", __FILE__, \
              __LINE__, #call, af_status_name(rc_), af_status_name(want), af_last_error(),         \
              (text));                                                                             \
    }                                                                                              \
  } while (0)

static void sleep_s(double s) {
  struct timespec ts;
  ts.tv_sec = (time_t)s;
  ts.tv_nsec = (long)((s - (double)ts.tv_sec) * 1e9);
  nanosleep(&ts, NULL);
}

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void test_library(void) {
  char names[256];
  size_t needed = 0;
  CHECK(af_abi_version() == AF_ABI_VERSION);
  CHECK(strlen(af_version()) >= 5);
  CHECK(strcmp(af_status_name(AF_ERR_SIZE), "AF_ERR_SIZE") == 0);
  CHECK(af_builtin_scenarios(NULL, 0, &needed) == AF_OK && needed > 4);
  CHECK(af_builtin_scenarios(names, sizeof names, NULL) == AF_OK);
  CHECK(strstr(names, "bend") != NULL && strstr(names, "aortic-arch") != NULL);
  CHECK_ERR(af_builtin_scenarios(names, 3, NULL), AF_ERR_SIZE, "buf holds 3");
}

static void test_bad_inputs(void) {
  af_sim sim = NULL, gone = NULL;
  af_report rep;
  double xyz[6];
  const char* bad_override[] = {"instrument.radius_m=-1"};
  const char* null_override[] = {NULL};

  /* bad scenarios: named, not a crash */
  CHECK_ERR(af_sim_create("no-such-scenario", NULL, 0, &sim), AF_ERR_INPUT,
            "unknown scenario 'no-such-scenario'");
  CHECK(sim == NULL);
  CHECK_ERR(af_sim_create("/nonexistent/dir/x.json", NULL, 0, &sim), AF_ERR_INPUT,
            "/nonexistent/dir/x.json");
  CHECK_ERR(af_sim_create("bend", bad_override, 1, &sim), AF_ERR_INPUT, "instrument.radius_m");
  CHECK_ERR(af_sim_create("bend", null_override, 1, &sim), AF_ERR_INPUT, "overrides[0] is NULL");
  CHECK_ERR(af_sim_create_json("{\"vessel\": ", NULL, 0, &sim), AF_ERR_INPUT, "<json>");
  CHECK_ERR(
      af_sim_create_json("{\"vessel\": {\"type\": \"straight\"}, \"bogus\": 1}", NULL, 0, &sim),
      AF_ERR_INPUT, "bogus");
  /* NULL pointers */
  CHECK_ERR(af_sim_create(NULL, NULL, 0, &sim), AF_ERR_NULL, "scenario is NULL");
  CHECK_ERR(af_sim_create("bend", NULL, 0, NULL), AF_ERR_NULL, "out is NULL");
  CHECK_ERR(af_sim_create("bend", NULL, 2, &sim), AF_ERR_NULL, "overrides is NULL");
  /* NULL and forged handles */
  CHECK_ERR(af_sim_step(NULL, 0.0, 0.0), AF_ERR_HANDLE, "af_sim is NULL");
  CHECK_ERR(af_sim_report(NULL, &rep, sizeof rep), AF_ERR_HANDLE, "af_sim is NULL");
  CHECK_ERR(af_sim_step((af_sim)(uintptr_t)0x123456789, 0.0, 0.0), AF_ERR_HANDLE,
            "invalid or destroyed");
  CHECK(af_sim_destroy(NULL) == AF_OK);

  /* a good one, then wrong sizes */
  CHECK(af_sim_create("straight", NULL, 0, &sim) == AF_OK && sim != NULL);
  CHECK_ERR(af_sim_report(sim, &rep, sizeof rep - 8), AF_ERR_SIZE, "out_size");
  CHECK_ERR(af_sim_report(sim, NULL, sizeof rep), AF_ERR_NULL, "out is NULL");
  CHECK_ERR(af_sim_nodes(sim, xyz, 6), AF_ERR_SIZE, "xyz (doubles) holds 6");
  {
    double w[4] = {0.5, 0.5, 0.0, 0.0};
    double bad[4] = {0.5, 0.6, 0.0, 0.0};
    double neg[4] = {1.5, -0.5, 0.0, 0.0};
    double nan4[4] = {NAN, 1.0, 0.0, 0.0};
    CHECK_ERR(af_sim_set_weights(sim, w, 3), AF_ERR_SIZE, "n (weights)");
    CHECK_ERR(af_sim_set_weights(sim, bad, 4), AF_ERR_ARGUMENT, "sum to");
    CHECK_ERR(af_sim_set_weights(sim, neg, 4), AF_ERR_ARGUMENT, "weights[1]");
    CHECK_ERR(af_sim_set_weights(sim, nan4, 4), AF_ERR_ARGUMENT, "weights[0]");
    CHECK_ERR(af_sim_load_weights(sim, "/nonexistent/weights.json"), AF_ERR_INPUT,
              "/nonexistent/weights.json");
  }
  {
    int32_t nb = 0;
    size_t np = 0;
    CHECK_ERR(af_sim_centerline(sim, 99, NULL, 0, &np, NULL), AF_ERR_ARGUMENT, "branch 99");
    CHECK(af_sim_centerline_branches(sim, &nb) == AF_OK && nb >= 1);
  }
  CHECK_ERR(af_sim_trajectory(sim, NULL, 0, NULL), AF_ERR_NULL, "n_steps is NULL");

  /* use after destroy: detected, also after the slot is reused by a new simulation */
  CHECK(af_sim_step(sim, 0.001, 0.0) == AF_OK);
  gone = sim;
  CHECK(af_sim_destroy(sim) == AF_OK);
  CHECK_ERR(af_sim_step(gone, 0.002, 0.0), AF_ERR_HANDLE, "invalid or destroyed af_sim");
  CHECK_ERR(af_sim_report(gone, &rep, sizeof rep), AF_ERR_HANDLE, "invalid or destroyed");
  CHECK_ERR(af_sim_destroy(gone), AF_ERR_HANDLE, "invalid or destroyed");
  CHECK(af_sim_create("straight", NULL, 0, &sim) == AF_OK);
  CHECK(sim != gone);
  CHECK_ERR(af_sim_step(gone, 0.002, 0.0), AF_ERR_HANDLE, "invalid or destroyed");
  CHECK(af_sim_step(sim, 0.002, 0.0) == AF_OK);
  CHECK(af_sim_destroy(sim) == AF_OK);

  /* sessions: the same checks */
  {
    af_session_options o;
    af_session s = NULL;
    af_host_force hf;
    CHECK_ERR(af_session_options_init(&o, sizeof o - 1), AF_ERR_SIZE, "sizeof(af_session_options)");
    CHECK(af_session_options_init(&o, sizeof o) == AF_OK);
    o.scenario = "no-such-scenario";
    CHECK_ERR(af_session_create(&o, &s), AF_ERR_INPUT, "unknown scenario");
    o.scenario = "bend";
    o.device = "carrier-pigeon";
    CHECK_ERR(af_session_create(&o, &s), AF_ERR_ARGUMENT, "carrier-pigeon");
    o.device = "virtual";
    o.max_force = NAN;
    CHECK_ERR(af_session_create(&o, &s), AF_ERR_ARGUMENT, "max_force");
    o.max_force = 5.0;
    o.struct_size = 8;
    CHECK_ERR(af_session_create(&o, &s), AF_ERR_SIZE, "struct_size");
    CHECK(af_session_options_init(&o, sizeof o) == AF_OK);
    o.scenario = "bend";
    CHECK(af_session_create(&o, &s) == AF_OK);
    CHECK_ERR(af_session_host_write(s, 0.0, 0.0), AF_ERR_STATE, "not \"host\"");
    CHECK_ERR(af_session_host_read(s, &hf, sizeof hf), AF_ERR_STATE, "not \"host\"");
    CHECK(af_session_destroy(s) == AF_OK);
    CHECK_ERR(af_session_start(s), AF_ERR_HANDLE, "invalid or destroyed af_session");
    CHECK_ERR(af_session_start(NULL), AF_ERR_HANDLE, "af_session is NULL");
  }
}

static void test_simulation(void) {
  af_sim a = NULL, b = NULL;
  af_report ra, rb;
  size_t n = 0, i;
  double* inputs;
  af_report* reports;
  int32_t nn = 0;
  double dt = 0.0;
  int same = 1;

  CHECK(af_sim_create("bend", NULL, 0, &a) == AF_OK);
  CHECK(af_sim_create("bend", NULL, 0, &b) == AF_OK);
  CHECK(af_sim_dt(a, &dt) == AF_OK && dt == 1e-3);
  CHECK(af_sim_trajectory(a, NULL, 0, &n) == AF_OK);
  CHECK(n == 24000); /* bend: 5 mm/s for 24 s at dt = 1 ms */
  inputs = malloc(2 * n * sizeof *inputs);
  reports = malloc(n * sizeof *reports);
  CHECK_ERR(af_sim_trajectory(a, inputs, n - 1, &n), AF_ERR_SIZE, "inputs (steps)");
  CHECK(af_sim_trajectory(a, inputs, n, &n) == AF_OK);
  CHECK(fabs(inputs[2 * (n - 1)] - 0.12) < 1e-12); /* 0.005 m/s * 24 s */
  CHECK_ERR(af_sim_run(a, inputs, n, reports, n - 1), AF_ERR_SIZE, "reports holds");

  /* a: the buffer in one call; b: step by step. Same engine, same bits. */
  CHECK(af_sim_run(a, inputs, n, reports, n) == AF_OK);
  for (i = 0; i < n; ++i) {
    CHECK(af_sim_step(b, inputs[2 * i], inputs[2 * i + 1]) == AF_OK);
    if (i % 4000 == 3999 || i + 1 == n) {
      CHECK(af_sim_report(b, &rb, sizeof rb) == AF_OK);
      same = same && memcmp(&rb, &reports[i], sizeof rb) == 0;
    }
  }
  CHECK(same);
  CHECK(af_sim_report(a, &ra, sizeof ra) == AF_OK);
  CHECK(memcmp(&ra, &reports[n - 1], sizeof ra) == 0);
  CHECK(fabs(ra.t - 24.0) < 1e-9);
  CHECK(fabs(ra.insertion - 0.12) < 1e-12);
  /* the paper's bend: the catheter touches the wall from about 6 s (docs/architecture.md §4) */
  {
    int touched = 0;
    for (i = 0; i < n; ++i)
      if (reports[i].contacts > 0) touched = 1;
    CHECK(touched);
    CHECK(reports[999].contacts == 0); /* at 1 s the tip is still in the straight inlet */
  }

  /* rendering data */
  CHECK(af_sim_node_count(a, &nn) == AF_OK && nn == 200);
  {
    double* xyz = malloc(3 * (size_t)nn * sizeof *xyz);
    double* fr = malloc(9 * (size_t)nn * sizeof *fr);
    double* rad = malloc((size_t)nn * sizeof *rad);
    int ortho = 1, along = 1;
    int k;
    CHECK(af_sim_nodes(a, xyz, 3 * (size_t)nn) == AF_OK);
    CHECK(fabs(xyz[3 * (nn - 1)] - ra.tip[0]) < 1e-15 &&
          fabs(xyz[3 * (nn - 1) + 1] - ra.tip[1]) < 1e-15);
    CHECK_ERR(af_sim_frames(a, fr, 9 * (size_t)nn - 1, NULL, 0), AF_ERR_SIZE, "frames");
    CHECK_ERR(af_sim_frames(a, NULL, 0, NULL, 0), AF_ERR_NULL, "both NULL");
    CHECK(af_sim_frames(a, fr, 9 * (size_t)nn, rad, (size_t)nn) == AF_OK);
    CHECK(rad[0] == 2.4e-3 && rad[nn - 1] == 2.4e-3); /* paper catheter r = 2.4 mm */
    for (k = 0; k < nn; ++k) {
      const double* f = fr + 9 * k;
      const int e = k < nn - 1 ? k : nn - 2;
      double ex = xyz[3 * e + 3] - xyz[3 * e], ey = xyz[3 * e + 4] - xyz[3 * e + 1],
             ez = xyz[3 * e + 5] - xyz[3 * e + 2];
      const double el = sqrt(ex * ex + ey * ey + ez * ez);
      int p, q;
      for (p = 0; p < 3; ++p)
        for (q = 0; q < 3; ++q) {
          const double d =
              f[3 * p] * f[3 * q] + f[3 * p + 1] * f[3 * q + 1] + f[3 * p + 2] * f[3 * q + 2];
          if (fabs(d - (p == q ? 1.0 : 0.0)) > 1e-9) ortho = 0;
        }
      ex /= el, ey /= el, ez /= el;
      if (fabs(f[0] * ex + f[1] * ey + f[2] * ez - 1.0) > 1e-9) along = 0;
    }
    CHECK(ortho); /* d3, d1, d2 orthonormal within 1e-9 */
    CHECK(along); /* d3 along the node's edge within 1e-9 */
    free(xyz);
    free(fr);
    free(rad);
  }
  {
    size_t nv = 0, nt = 0;
    float* v;
    uint32_t* t;
    int32_t nb = 0, parent = 7;
    size_t np = 0;
    int in_range = 1;
    CHECK(af_sim_surface(a, NULL, 0, NULL, 0, &nv, &nt) == AF_OK);
    CHECK(nv > 100 && nt > 100);
    v = malloc(3 * nv * sizeof *v);
    t = malloc(3 * nt * sizeof *t);
    CHECK_ERR(af_sim_surface(a, v, 3 * nv, t, 3 * nt - 1, &nv, &nt), AF_ERR_SIZE, "triangles");
    CHECK(af_sim_surface(a, v, 3 * nv, t, 3 * nt, &nv, &nt) == AF_OK);
    for (i = 0; i < 3 * nt; ++i)
      if (t[i] >= nv) in_range = 0;
    CHECK(in_range);
    CHECK(af_sim_centerline_branches(a, &nb) == AF_OK && nb == 1);
    CHECK(af_sim_centerline(a, 0, NULL, 0, &np, &parent) == AF_OK && np >= 2 && parent == -1);
    {
      double* c = malloc(4 * np * sizeof *c);
      CHECK(af_sim_centerline(a, 0, c, 4 * np, &np, NULL) == AF_OK);
      CHECK(c[3] == 0.004); /* bend: lumen radius 4 mm */
      /* a procedural lumen's display surface: tube rings of that radius (float precision) */
      {
        const double dx = v[0] - c[0], dy = v[1] - c[1], dz = v[2] - c[2];
        CHECK(fabs(sqrt(dx * dx + dy * dy + dz * dz) - 0.004) < 1e-6);
        CHECK(nv == 16 * np);
      }
      free(c);
    }
    free(v);
    free(t);
  }

  /* weights: set, read back, and they change the fused force but not the components */
  {
    double w[4] = {0.25, 0.75, 0.0, 0.0}, got[4];
    af_report r1, r2;
    CHECK(af_sim_set_weights(a, w, 4) == AF_OK);
    CHECK(af_sim_weights(a, got, 4) == AF_OK && got[0] == 0.25 && got[1] == 0.75);
    CHECK(af_sim_reset(b) == AF_OK);
    CHECK(af_sim_reset(a) == AF_OK);
    CHECK(af_sim_run(a, inputs, 10000, NULL, 0) == AF_OK);
    CHECK(af_sim_run(b, inputs, 10000, NULL, 0) == AF_OK);
    CHECK(af_sim_report(a, &r1, sizeof r1) == AF_OK && af_sim_report(b, &r2, sizeof r2) == AF_OK);
    CHECK(r1.t == 10.0 && r1.f_collision == r2.f_collision && r1.f_friction == r2.f_friction);
    CHECK(r1.f_collision > 0); /* in contact at 10 s */
    /* F_z = sum W_i F_i (paper eq. 12), to rounding */
    CHECK(fabs(r1.f_fused - (0.25 * r1.f_collision + 0.75 * r1.f_friction)) <=
          1e-12 * fabs(r1.f_sum) + 1e-15);
  }
  /* a non-finite input is the engine's business: rejected and reported, not an error */
  {
    af_report r;
    CHECK(af_sim_step(a, NAN, 0.0) == AF_OK);
    CHECK(af_sim_report(a, &r, sizeof r) == AF_OK && (r.events & AF_EVENT_INPUT_REJECTED));
  }
  free(inputs);
  free(reports);
  CHECK(af_sim_destroy(a) == AF_OK && af_sim_destroy(b) == AF_OK);
}

/* host-driven device: the host pushes at 50 mm/s, reads forces every millisecond; the commands
 * never exceed the limit; when the host stalls, the watchdog ramps the force to zero */
static void test_host_session(void) {
  af_session_options o;
  af_session s = NULL;
  af_host_force hf;
  af_snapshot snap;
  const double max_force = 0.05; /* [N] far below the contact forces of this push */
  double t0, t, peak = 0.0, peak_engine = 0.0;
  int finite = 1, connected_seen = 0;

  CHECK(af_session_options_init(&o, sizeof o) == AF_OK);
  o.scenario = "bend";
  o.device = "host";
  o.max_force = max_force;
  CHECK(af_session_create(&o, &s) == AF_OK);
  CHECK_ERR(af_session_snapshot(s, &snap, sizeof snap), AF_ERR_STATE, "no snapshot yet");
  CHECK(af_session_start(s) == AF_OK);
  CHECK_ERR(af_session_start(s), AF_ERR_STATE, "already started");
  t0 = now_s();
  while ((t = now_s() - t0) < 1.5) {
    CHECK(af_session_host_write(s, 0.05 * t, 0.0) == AF_OK);
    CHECK(af_session_host_read(s, &hf, sizeof hf) == AF_OK);
    if (!isfinite(hf.force) || !isfinite(hf.torque)) finite = 0;
    if (fabs(hf.force) > peak) peak = fabs(hf.force);
    if (hf.connected) connected_seen = 1;
    if (af_session_snapshot(s, &snap, sizeof snap) == AF_OK &&
        fabs(snap.report.f_fused) > peak_engine)
      peak_engine = fabs(snap.report.f_fused);
    sleep_s(0.001);
  }
  CHECK(finite);
  CHECK(connected_seen);
  CHECK(hf.commands > 100); /* about 1500 at 1 kHz; loose for a loaded machine */
  CHECK(peak <= max_force);
  CHECK(peak_engine > max_force); /* the engine's force was above the limit: the clamp acted */
  CHECK(af_session_snapshot(s, &snap, sizeof snap) == AF_OK);
  CHECK(snap.link == AF_LINK_CONNECTED && snap.report.insertion > 0.02);
  {
    int32_t nn = 0;
    double xyz[3 * 200];
    CHECK(af_session_nodes(s, xyz, sizeof xyz / sizeof xyz[0], &nn) == AF_OK && nn == 200);
  }
  /* the host stalls: stale after 0.1 s, watchdog 0.05 s, ramp 5 ms */
  sleep_s(0.5);
  CHECK(af_session_host_read(s, &hf, sizeof hf) == AF_OK);
  CHECK(hf.force == 0.0);
  CHECK(hf.connected == 0);
  CHECK(af_session_snapshot(s, &snap, sizeof snap) == AF_OK && snap.link == AF_LINK_LOST);
  /* and comes back */
  t0 = now_s();
  while (now_s() - t0 < 0.3) {
    CHECK(af_session_host_write(s, 0.075, 0.0) == AF_OK);
    sleep_s(0.001);
  }
  CHECK(af_session_host_read(s, &hf, sizeof hf) == AF_OK && hf.connected == 1);
  CHECK(af_session_snapshot(s, &snap, sizeof snap) == AF_OK && snap.link == AF_LINK_CONNECTED);
  CHECK(af_session_stop(s) == AF_OK);
  {
    int32_t stopped = 0;
    CHECK(af_session_wait(s, 5.0, &stopped) == AF_OK && stopped == 1);
  }
  CHECK(af_session_destroy(s) == AF_OK);
  CHECK_ERR(af_session_host_write(s, 0.0, 0.0), AF_ERR_HANDLE, "invalid or destroyed");
}

/* destroying a simulation while another thread steps it: the step in flight completes, the
 * next one gets AF_ERR_HANDLE (no crash, no use of freed memory; run under ASan/TSan too) */
struct stepper {
  af_sim sim;
  long ok;
  int last_rc;
};
static void* step_until_gone(void* arg) {
  struct stepper* st = (struct stepper*)arg;
  for (;;) {
    const int rc = af_sim_step(st->sim, 0.001, 0.0);
    if (rc != AF_OK) {
      st->last_rc = rc;
      return NULL;
    }
    ++st->ok;
  }
}
static void test_destroy_while_stepping(void) {
  struct stepper st;
  pthread_t th;
  const char* ov[] = {"instrument.n_nodes=20"};
  st.ok = 0;
  st.last_rc = AF_OK;
  CHECK(af_sim_create("straight", ov, 1, &st.sim) == AF_OK);
  CHECK(pthread_create(&th, NULL, step_until_gone, &st) == 0);
  sleep_s(0.05);
  CHECK(af_sim_destroy(st.sim) == AF_OK);
  CHECK(pthread_join(th, NULL) == 0);
  CHECK(st.ok > 0);
  CHECK(st.last_rc == AF_ERR_HANDLE);
}

/* the virtual device plays the scenario's trajectory for a set duration */
static void test_virtual_session(void) {
  af_session_options o;
  af_session s = NULL;
  af_snapshot snap;
  int32_t stopped = 0;
  CHECK(af_session_options_init(&o, sizeof o) == AF_OK);
  o.scenario = "bend";
  o.play_trajectory = 1;
  o.duration = 0.3;
  CHECK(af_session_create(&o, &s) == AF_OK);
  CHECK(af_session_start(s) == AF_OK);
  CHECK(af_session_wait(s, 10.0, &stopped) == AF_OK && stopped == 1);
  CHECK(af_session_snapshot(s, &snap, sizeof snap) == AF_OK);
  CHECK(snap.tick == 299 && snap.run == AF_RUN_STOPPED && snap.link == AF_LINK_VIRTUAL);
  CHECK(fabs(snap.report.insertion - 0.005 * 0.3) < 1e-12);
  CHECK(af_session_destroy(s) == AF_OK);
}

int main(int argc, char** argv) {
  const char* only = argc > 1 ? argv[1] : "";
  if (!*only || strcmp(only, "library") == 0) test_library();
  if (!*only || strcmp(only, "bad_inputs") == 0) test_bad_inputs();
  if (!*only || strcmp(only, "simulation") == 0) test_simulation();
  if (!*only || strcmp(only, "host_session") == 0) test_host_session();
  if (!*only || strcmp(only, "virtual_session") == 0) test_virtual_session();
  if (!*only || strcmp(only, "destroy_while_stepping") == 0) test_destroy_while_stepping();
  printf("%d checks, %d failed\n", g_checks, g_failures);
  return g_failures == 0 ? 0 : 1;
}
