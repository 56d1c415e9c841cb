/* A minimal C consumer: build a scenario, step it, print the forces.
 *   c_consumer [scenario] [steps]      e.g. c_consumer bend 8000 */
#include <angioforce/angioforce.h>
#include <stdio.h>
#include <stdlib.h>

int main(int argc, char** argv) {
  const char* scenario = argc > 1 ? argv[1] : "bend";
  const long steps = argc > 2 ? atol(argv[2]) : 8000;
  af_sim sim = NULL;
  af_report r;
  double dt = 0.0;
  long i;
  if (af_abi_version() != AF_ABI_VERSION) {
    fprintf(stderr, "libangioforce ABI %d, header %d\n", af_abi_version(), AF_ABI_VERSION);
    return 1;
  }
  if (af_sim_create(scenario, NULL, 0, &sim) != AF_OK) {
    fprintf(stderr, "error: %s\n", af_last_error());
    return 1;
  }
  af_sim_dt(sim, &dt);
  for (i = 1; i <= steps; ++i) {
    /* push at 5 mm/s, no rotation */
    if (af_sim_step(sim, 0.005 * (double)i * dt, 0.0) != AF_OK) {
      fprintf(stderr, "error: %s\n", af_last_error());
      return 1;
    }
  }
  af_sim_report(sim, &r, sizeof r);
  printf(
      "%s: %ld steps, t = %.3f s, insertion = %.4f m, f_fused = %.6g N, contacts = %d "
      "(angioforce %s)\n",
      scenario, steps, r.t, r.insertion, r.f_fused, (int)r.contacts, af_version());
  af_sim_destroy(sim);
  return 0;
}
