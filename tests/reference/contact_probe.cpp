// Measurement tool (not a test): both engines on the `bend` training trajectory in lockstep,
// and at the given times the wall force of each binned by arc length from the tip, with the
// deepest deformation per bin (docs/reference-engine.md "Agreement between the engines").
//
//   build/bin/reference_contact_probe [--fixed-contacts] [--no-access-clamp] SEGMENTS T1 [T2 ...]
//   (times in s, increasing; the switches restore the earlier reference mapping)
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include "angioforce/io/scenario.hpp"
#include "angioforce/reference/reference.hpp"
#include "angioforce/sim/model.hpp"

namespace {

using af::Vec3;

// arc length from the first point of `poly` to the point of it nearest to p [m]
double arc_along(const std::vector<Vec3>& poly, const Vec3& p) {
  double best = 1e300, arc = 0.0, acc = 0.0;
  for (std::size_t i = 0; i + 1 < poly.size(); ++i) {
    const Vec3 a = poly[i], b = poly[i + 1];
    const double len = (b - a).norm();
    const double t = len > 0.0 ? std::clamp((p - a).dot(b - a) / (len * len), 0.0, 1.0) : 0.0;
    const double d = (a + t * (b - a) - p).norm();
    if (d < best) {
      best = d;
      arc = acc + t * len;
    }
    acc += len;
  }
  return arc;
}

}  // namespace

int run(int argc, char** argv) {
  af::ReferenceOptions opt;
  int first = 1;
  for (; first < argc && argv[first][0] == '-'; ++first) {
    const std::string sw = argv[first];
    if (sw == "--fixed-contacts") {
      opt.contacts_by_rod_length = false;
    } else if (sw == "--no-access-clamp") {
      opt.clamp_at_access = false;
    } else {
      std::fprintf(stderr, "reference_contact_probe: error: unknown switch %s\n", sw.c_str());
      return 2;
    }
  }
  if (argc - first < 2) {
    std::fprintf(stderr,
                 "usage: reference_contact_probe [--fixed-contacts] [--no-access-clamp] "
                 "SEGMENTS T1 [T2 ...]\n");
    return 2;
  }
  const int n_seg = std::atoi(argv[first]);
  const af::Scenario sc = af::load_scenario("bend");
  const af::Model m = af::build_model(sc.spec);
  const af::Trajectory traj = af::load_trajectory_csv(
      std::string(AF_SOURCE_DIR) + "/scenarios/trajectories/bend-constant-5mm_s.csv");
  opt.n_segments = n_seg;
  double q_max = 0.0;
  for (double q : traj.insertion) q_max = std::max(q_max, q);
  af::ReferenceSim ref(m, opt, q_max, 0.0);
  af::State s = af::make_state(m);
  af::Workspace w = af::make_workspace(m);
  const double dt = m.spec.dt;
  constexpr double kBin = 2e-3;  // [m]
  constexpr int kBins = 60;
  long j = 0;
  for (int a = first + 1; a < argc; ++a) {
    const double t_at = std::atof(argv[a]);
    af::StepReport rr;
    while (static_cast<double>(j + 1) * dt <= t_at + 1e-9) {
      ++j;
      const af::DeviceInput in = traj.at(static_cast<double>(j) * dt);
      af::step(m, s, w, in);
      rr = ref.step(in);
    }
    std::printf(
        "t = %.3f s: f_collision ours %.1f mN, reference %.1f mN; f_proximal ours %.1f, "
        "reference %.1f mN\n",
        static_cast<double>(j) * dt, 1e3 * s.report.f_collision, 1e3 * rr.f_collision,
        1e3 * s.report.f_proximal, 1e3 * rr.f_proximal);
    // each engine's centreline, tip first
    std::vector<Vec3> po(s.x.rbegin(), s.x.rend());
    std::vector<Vec3> pr{ref.tip_position()};
    const std::vector<Vec3> cc = ref.capsule_centres();
    pr.insert(pr.end(), cc.rbegin(), cc.rend());
    std::vector<double> fo(kBins, 0.0), fr(kBins, 0.0), dxo(kBins, 0.0), dxr(kBins, 0.0);
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      const af::NodeContact& nc = s.contact[i];
      if (!(nc.normal_force > 0.0)) continue;
      const int k = std::min(kBins - 1, static_cast<int>(arc_along(po, s.x[i]) / kBin));
      fo[k] += nc.normal_force;
      dxo[k] = std::max(dxo[k], nc.deformation);
    }
    for (const af::ReferenceContact& c : ref.contacts()) {
      const int k = std::min(kBins - 1, static_cast<int>(arc_along(pr, c.position) / kBin));
      fr[k] += c.normal_force;
      dxr[k] = std::max(dxr[k], c.depth);
    }
    std::printf(
        "  arc from tip [mm] | f ours [mN] | f reference [mN] | dX ours [mm] | dX reference "
        "[mm]\n");
    for (int k = 0; k < kBins; ++k)
      if (fo[k] > 0.0 || fr[k] > 0.0)
        std::printf("  %2.0f-%-2.0f | %6.1f | %6.1f | %.3f | %.3f\n", 1e3 * kBin * k,
                    1e3 * kBin * (k + 1), 1e3 * fo[k], 1e3 * fr[k], 1e3 * dxo[k], 1e3 * dxr[k]);
    std::fflush(stdout);
  }
  return 0;
}

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reference_contact_probe: error: %s\n", e.what());
    return 1;
  }
}
