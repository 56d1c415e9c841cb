/* angioforce C ABI (C99): the only header a C, C#, Unity or Unreal user includes.
 *
 * Conventions (docs/embedding.md):
 * - Handles (af_sim, af_session) are opaque values, never pointers to dereference. They come
 *   from a table inside the library that checks a generation count: a handle that was
 *   destroyed, never created, or is NULL gives AF_ERR_HANDLE, never undefined behaviour.
 * - Every function returns an int status: AF_OK (0) or a negative AF_ERR_* code. On an error,
 *   af_last_error() gives a one-line message for the calling thread.
 * - No C++ exception ever leaves a function of this header.
 * - Every pointer and size argument is checked. Buffers are the caller's; a function that
 *   fills a buffer takes its capacity in elements and reports the count it needs, so a call
 *   with a NULL buffer and capacity 0 asks for the size.
 * - Structs the library fills carry their size as an argument (pass sizeof(struct)), so an old
 *   caller compiled against another layout gets AF_ERR_SIZE instead of a corrupted struct.
 * - Units are SI: metres, radians, seconds, newtons, newton-metres.
 *
 * Threading (per function below, "thread:"):
 * - Different handles may be used from different threads at the same time.
 * - One af_sim is used by one thread at a time (the caller serializes); reading functions on
 *   the same af_sim may run together but not with a step.
 * - An af_session is thread-safe: any thread may call its functions at any time. Its haptic
 *   loop runs on its own thread; the host-driven device functions (af_session_host_*) and
 *   af_session_snapshot are lock-free towards that thread and never block it.
 * - Destroying a handle while another thread is inside a call on it is safe: the call in
 *   flight completes, later calls get AF_ERR_HANDLE.
 */
#ifndef ANGIOFORCE_ANGIOFORCE_H
#define ANGIOFORCE_ANGIOFORCE_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#if defined(_WIN32) && defined(AF_BUILDING_LIBRARY)
#define AF_API __declspec(dllexport)
#elif defined(_WIN32)
#define AF_API __declspec(dllimport)
#elif defined(__GNUC__)
#define AF_API __attribute__((visibility("default")))
#else
#define AF_API
#endif

/* The ABI version this header describes; af_abi_version() returns the library's. A library
 * with another ABI version is not compatible with this header. */
#define AF_ABI_VERSION 1

/* ---- status codes ---------------------------------------------------------------------- */
enum {
  AF_OK = 0,
  AF_ERR_NULL = -1,     /* a required pointer argument was NULL */
  AF_ERR_HANDLE = -2,   /* NULL, destroyed or unknown handle */
  AF_ERR_SIZE = -3,     /* buffer too small, or a struct size that does not match */
  AF_ERR_INPUT = -4,    /* bad scenario, file, JSON, override or weights (message says where) */
  AF_ERR_ARGUMENT = -5, /* an argument out of range or not finite */
  AF_ERR_STATE = -6,    /* not allowed now (e.g. session started twice, not host-driven) */
  AF_ERR_DEVICE = -7,   /* the device could not be opened */
  AF_ERR_INTERNAL = -8  /* an unexpected failure inside the library (message says what) */
};

/* ---- handles ----------------------------------------------------------------------------- */
typedef struct af_sim_* af_sim;         /* a simulation: model + state, stepped by the caller */
typedef struct af_session_* af_session; /* a haptic session: fixed-rate loop on its own thread */

/* ---- library ----------------------------------------------------------------------------- */
/* The library's ABI version (compare with AF_ABI_VERSION). thread: any. */
AF_API int af_abi_version(void);
/* The release, "MAJOR.MINOR.PATCH"; static storage. thread: any. */
AF_API const char* af_version(void);
/* The message of the calling thread's last failed call ("" if none); valid until that thread's
 * next failing call. thread: any (per thread). */
AF_API const char* af_last_error(void);
/* The name of a status code ("AF_ERR_SIZE"); static storage. thread: any. */
AF_API const char* af_status_name(int status);
/* Names of the built-in scenarios, comma-separated, into `buf` (NUL-terminated);
 * `*needed` (may be NULL) gets the size incl. the NUL. thread: any. */
AF_API int af_builtin_scenarios(char* buf, size_t capacity, size_t* needed);

/* ---- step report --------------------------------------------------------------------------
 * Every column of the trace CSV (docs/scenario.md "Trace CSV") plus the step's events. */
typedef struct af_report {
  double t;               /* [s] */
  double insertion;       /* [m] accepted proximal insertion */
  double rotation;        /* [rad] accepted proximal rotation */
  double tip[3];          /* [m] tip position */
  double f_collision;     /* [N] component totals (docs/architecture.md §3) */
  double f_friction;      /* [N] */
  double f_blood;         /* [N] */
  double f_viscous;       /* [N] */
  double f_sum;           /* [N] plain sum of the components */
  double f_fused;         /* [N] fused force F_z */
  double f_proximal;      /* [N] axial reaction at the driven end, > 0 resists insertion */
  double torque_proximal; /* [N m] reaction torque at the driven end */
  double max_deformation; /* [m] largest wall deformation of the step */
  int32_t contacts;       /* contact elements (nodes and edge midpoints) touching the wall */
  uint32_t events;        /* AF_EVENT_* bits */
  double tip_rotation;    /* [rad] rotation of the tip's material frame about its tangent */
  int32_t tip_branch;     /* centerline branch the tip is in (af_sim_centerline order), -1 */
  uint32_t reserved;      /* always 0: the struct has no padding, so memcmp compares values */
} af_report;

#define AF_EVENT_EXCESSIVE_DEFORMATION 1u /* an element exceeded the collision model's cap */
#define AF_EVENT_NON_FINITE 2u            /* the state went non-finite; forces zeroed, reset */
#define AF_EVENT_INPUT_REJECTED 4u        /* input not finite or out of range; previous kept */

/* ---- simulation -------------------------------------------------------------------------- */
/* Builds a simulation from a built-in scenario name or a scenario file path, with
 * `n_overrides` "key.path=value" overrides (as `angioforce simulate --set`; `overrides` may be
 * NULL when n_overrides is 0). The rod starts straight in the sheath at insertion 0.
 * thread: any. */
AF_API int af_sim_create(const char* scenario, const char* const* overrides, size_t n_overrides,
                         af_sim* out);
/* The same from the scenario's JSON text; relative file paths inside resolve against the
 * current directory, messages name "<json>". thread: any. */
AF_API int af_sim_create_json(const char* json, const char* const* overrides, size_t n_overrides,
                              af_sim* out);
/* Destroys a simulation. A NULL handle is a no-op (AF_OK); a destroyed one gives
 * AF_ERR_HANDLE. thread: any. */
AF_API int af_sim_destroy(af_sim sim);
/* Back to the initial state (t = 0, insertion 0); keeps the weights. thread: owner. */
AF_API int af_sim_reset(af_sim sim);
/* One step of dt with the proximal input (insertion [m], rotation [rad]). A non-finite input
 * is rejected by the engine (AF_EVENT_INPUT_REJECTED in the report), not an error.
 * Allocation-free. thread: owner. */
AF_API int af_sim_step(af_sim sim, double insertion, double rotation);
/* `n_steps` steps from `inputs` (2 doubles per step: insertion, rotation). When `reports` is
 * not NULL, report i of step i goes there; `reports_capacity` must then be >= n_steps.
 * thread: owner. */
AF_API int af_sim_run(af_sim sim, const double* inputs, size_t n_steps, af_report* reports,
                      size_t reports_capacity);
/* The scenario's own trajectory as the per-step inputs `angioforce simulate` feeds to the
 * engine (2 doubles per step, step j = 1..n at t = j dt); `*n_steps` gets n. AF_ERR_INPUT
 * when the scenario has none. Only trajectories that start at insertion 0 and rotation 0
 * (`simulate` feeds the others first). thread: owner or readers. */
AF_API int af_sim_trajectory(af_sim sim, double* inputs, size_t capacity_steps, size_t* n_steps);
/* The last step's report into `*out`; `out_size` must be sizeof(af_report). thread: readers. */
AF_API int af_sim_report(af_sim sim, af_report* out, size_t out_size);
/* [s] time step; node count. thread: readers. */
AF_API int af_sim_dt(af_sim sim, double* dt);
AF_API int af_sim_node_count(af_sim sim, int32_t* n_nodes);
/* Node positions [m], 3 doubles per node from the proximal end (0) to the tip (n-1);
 * `capacity` in doubles must be >= 3 n. thread: readers. */
AF_API int af_sim_nodes(af_sim sim, double* xyz, size_t capacity);
/* For rendering: per node the material frame as three unit vectors (tangent d3 towards the
 * tip, then d1 and d2, 9 doubles per node) following the rod's twist, and the outer radius
 * [m]. Either buffer may be NULL; capacities in doubles: frames >= 9 n, radius >= n.
 * thread: readers. */
AF_API int af_sim_frames(af_sim sim, double* frames, size_t frames_capacity, double* radius,
                         size_t radius_capacity);

/* The lumen's display surface: vertices [m] (3 floats each) and triangles (3 indices each):
 * the CT surface mesh of a mesh lumen; for a procedural lumen, tubes of the lumen radius
 * around its centerline (16 vertices per centerline point).
 * Counts go to *n_vertices / *n_triangles (required); buffers may be NULL with capacity 0 to
 * ask; capacities in floats / indices. thread: readers. */
AF_API int af_sim_surface(af_sim sim, float* vertices, size_t vertices_capacity,
                          uint32_t* triangles, size_t triangles_capacity, size_t* n_vertices,
                          size_t* n_triangles);
/* Centerline: number of branches; then branch `branch`'s points, 4 doubles each (x, y, z [m],
 * lumen radius [m]); `*n_points` gets the count, `*parent` (may be NULL) the parent branch
 * (-1 for a root). thread: readers. */
AF_API int af_sim_centerline_branches(af_sim sim, int32_t* n_branches);
AF_API int af_sim_centerline(af_sim sim, int32_t branch, double* xyzr, size_t capacity,
                             size_t* n_points, int32_t* parent);

/* ---- calibration ------------------------------------------------------------------------- */
#define AF_NUM_COMPONENTS 4 /* collision, friction, blood, viscous */
/* Replaces the fusion weights with those of a weights.json written by `angioforce calibrate`.
 * thread: owner. */
AF_API int af_sim_load_weights(af_sim sim, const char* path);
/* Sets the fusion weights (collision, friction, blood, viscous): finite, >= 0, sum 1 within
 * 1e-9; a 0 weight leaves that component out. `n` must be AF_NUM_COMPONENTS. thread: owner. */
AF_API int af_sim_set_weights(af_sim sim, const double* weights, size_t n);
AF_API int af_sim_weights(af_sim sim, double* weights, size_t n);

/* ---- haptic session ---------------------------------------------------------------------- */
#define AF_FEEDBACK_FUSED 0    /* command F_z of the fusion (the paper's feedback) */
#define AF_FEEDBACK_PROXIMAL 1 /* command the rod's reaction at the driven end */

/* Options; fill with af_session_options_init, then change what you need. Strings are copied
 * by af_session_create. */
typedef struct af_session_options {
  size_t struct_size;           /* sizeof(af_session_options), set by af_session_options_init */
  const char* scenario;         /* built-in name or scenario file path; default "aortic-arch" */
  const char* const* overrides; /* "key.path=value" strings, n_overrides of them */
  size_t n_overrides;
  /* "virtual" (the built-in device; keys or the scenario's trajectory move it),
   * "serial:<path>[@baud]", "udp:<host>:<port>", or "host" (host-driven: the application
   * writes the motion with af_session_host_write and reads the force with
   * af_session_host_read). Default "virtual". */
  const char* device;
  double rate;              /* [Hz] haptic rate, default 1000 */
  double duration;          /* [s] stop after this long; 0 = until stopped */
  const char* weights_path; /* weights.json to use, or NULL */
  double max_force;         /* [N] safety clamp, default 5 (also limited by the device's max) */
  double max_torque;        /* [N m] default 0.05 */
  double force_slew;        /* [N/s] default 200 */
  double torque_slew;       /* [N m/s] default 2 */
  double watchdog;          /* [s] no motion this long -> force ramps to zero; default 0.05 */
  int32_t feedback;         /* AF_FEEDBACK_*; default AF_FEEDBACK_FUSED */
  int32_t realtime;         /* 1: ask for SCHED_FIFO; default 0 */
  int32_t play_trajectory;  /* virtual device: 1 plays the scenario's trajectory; default 0 */
  const char* record_path;  /* .afrec to write, or NULL */
} af_session_options;

/* Fills defaults. `size` must be sizeof(af_session_options). thread: any. */
AF_API int af_session_options_init(af_session_options* options, size_t size);
/* Loads the scenario, builds the model, opens the device; does not start. thread: any. */
AF_API int af_session_create(const af_session_options* options, af_session* out);
/* Starts the haptic loop (once). thread: any. */
AF_API int af_session_start(af_session session);
/* Asks the loop to stop; returns at once. thread: any. */
AF_API int af_session_stop(af_session session);
/* Waits up to `timeout` [s] (< 0: forever) for the session to stop; `*stopped` (may be NULL)
 * says whether it did. thread: any. */
AF_API int af_session_wait(af_session session, double timeout, int32_t* stopped);
/* Stops, joins and destroys. NULL is a no-op. thread: any (not from a log callback). */
AF_API int af_session_destroy(af_session session);

/* Pauses (1) or resumes (0) the engine; paused, the force ramps to zero. thread: any. */
AF_API int af_session_pause(af_session session, int32_t paused);
/* Virtual device without a trajectory: held keys move it (push/pull at 20 mm/s, rotate at
 * 1 rad/s). thread: any. */
AF_API int af_session_keys(af_session session, int32_t push, int32_t pull, int32_t rotate_ccw,
                           int32_t rotate_cw);

#define AF_LINK_VIRTUAL 0
#define AF_LINK_HANDSHAKE 1
#define AF_LINK_CONNECTED 2
#define AF_LINK_LOST 3
#define AF_RUN_RUNNING 0
#define AF_RUN_PAUSED 1
#define AF_RUN_STOPPED 2

/* The latest state of the running session (published every tick). */
typedef struct af_snapshot {
  uint64_t tick;
  double t;               /* [s] session time */
  af_report report;       /* the engine's step report of that tick */
  double insertion_speed; /* [m/s] */
  double force_command;   /* [N] axial force commanded to the device, after safety */
  double torque_command;  /* [N m] */
  double weights[AF_NUM_COMPONENTS];
  int32_t tip_branch;      /* centerline branch the tip is in, -1 if unknown */
  double tip_arc_length;   /* [m] along that branch */
  int32_t link;            /* AF_LINK_* */
  int32_t run;             /* AF_RUN_* */
  int32_t force_warning;   /* 1: |f_proximal| above the warning threshold */
  int32_t n_nodes;         /* nodes in the snapshot (af_session_nodes) */
  uint64_t frames_dropped; /* malformed or rejected device frames */
  uint64_t overruns;       /* loop ticks that missed their deadline */
  double period_p99;       /* [s] loop period, 99th percentile (updated every 0.1 s) */
  double compute_p99;      /* [s] compute time per tick, 99th percentile */
} af_snapshot;

/* Latest snapshot into `*out` (`out_size` = sizeof(af_snapshot)); AF_ERR_STATE before the
 * first tick. Lock-free towards the haptic thread. thread: any. */
AF_API int af_session_snapshot(af_session session, af_snapshot* out, size_t out_size);
/* Node positions [m] of the latest snapshot (float precision), 3 doubles per node;
 * `*n_nodes` gets the count. thread: any. */
AF_API int af_session_nodes(af_session session, double* xyz, size_t capacity, int32_t* n_nodes);

/* Host-driven device ("host"): what the host last received, as a device would. */
typedef struct af_host_force {
  double force;      /* [N] axial force command after clamp, slew limit and watchdog */
  double torque;     /* [N m] */
  uint32_t flags;    /* AF_FORCE_* bits */
  int32_t connected; /* 1 while the session accepts the host's motion */
  uint64_t commands; /* force commands received so far */
} af_host_force;

#define AF_FORCE_LINK_LOST 1u /* watchdog tripped: ramping to zero */
#define AF_FORCE_CLAMPED 2u   /* clamped to the limits */
#define AF_FORCE_SLEW_LIMITED 4u
#define AF_FORCE_FAULT 8u /* the engine produced a non-finite value; 0 sent */

/* Writes the host's current motion (insertion [m], rotation [rad]); the session samples the
 * latest value at its own rate. Call it every frame: motion older than the watchdog counts as
 * a lost link and the force ramps to zero. Lock-free. thread: any (one writer at a time). */
AF_API int af_session_host_write(af_session session, double insertion, double rotation);
/* The latest force command (`out_size` = sizeof(af_host_force)). Lock-free. thread: any. */
AF_API int af_session_host_read(af_session session, af_host_force* out, size_t out_size);

#ifdef __cplusplus
}
#endif

#endif /* ANGIOFORCE_ANGIOFORCE_H */
