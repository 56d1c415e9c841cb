// A minimal C++ consumer: the C ABI behind a small RAII wrapper that turns status codes into
// exceptions (how a C++ engine such as Unreal would hold it).
//   cpp_consumer [scenario] [steps]
#include <angioforce/angioforce.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

void check(int status) {
  if (status != AF_OK)
    throw std::runtime_error(std::string(af_status_name(status)) + ": " + af_last_error());
}

class Simulation {
 public:
  explicit Simulation(const std::string& scenario) {
    af_sim s = nullptr;
    check(af_sim_create(scenario.c_str(), nullptr, 0, &s));
    sim_.reset(s);
  }
  void step(double insertion, double rotation) {
    check(af_sim_step(sim_.get(), insertion, rotation));
  }
  af_report report() const {
    af_report r;
    check(af_sim_report(sim_.get(), &r, sizeof r));
    return r;
  }
  double dt() const {
    double dt = 0;
    check(af_sim_dt(sim_.get(), &dt));
    return dt;
  }
  std::vector<double> nodes() const {
    std::int32_t n = 0;
    check(af_sim_node_count(sim_.get(), &n));
    std::vector<double> xyz(3 * static_cast<std::size_t>(n));
    check(af_sim_nodes(sim_.get(), xyz.data(), xyz.size()));
    return xyz;
  }

 private:
  struct Destroy {
    void operator()(af_sim s) const noexcept { af_sim_destroy(s); }
  };
  std::unique_ptr<af_sim_, Destroy> sim_;
};

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string scenario = argc > 1 ? argv[1] : "bend";
    const long steps = argc > 2 ? std::atol(argv[2]) : 8000;
    Simulation sim(scenario);
    for (long i = 1; i <= steps; ++i) sim.step(0.005 * static_cast<double>(i) * sim.dt(), 0.0);
    const af_report r = sim.report();
    const std::vector<double> x = sim.nodes();
    std::printf(
        "%s: %ld steps, t = %.3f s, f_fused = %.6g N, tip = (%.4f, %.4f, %.4f) m, "
        "%zu nodes\n",
        scenario.c_str(), steps, r.t, r.f_fused, x[x.size() - 3], x[x.size() - 2], x[x.size() - 1],
        x.size() / 3);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
