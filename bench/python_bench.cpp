// Python binding speed (docs/embedding.md, "Python", and the README): the same step from C++ and
// from Python (the overhead of a Python step), one NavigationEnv's steps per second (next to
// CathSim's 83 Hz control rate), and VectorEnv with K = 64 on 1 and 2 threads. The interpreter
// is embedded; it imports the package from the build tree (AF_PYTHON_DIR).
#include <benchmark/benchmark.h>
#include <pybind11/embed.h>

#include <string>

#include "engine.hpp"

namespace py = pybind11;

namespace {

constexpr int kLoop = 1000;  // Python steps per timed iteration

// __main__'s namespace with the package imported (never freed: it must outlive no interpreter)
py::dict& globals() {
  static py::dict* g = [] {
    auto* d = new py::dict(py::module_::import("__main__").attr("__dict__"));
    py::module_::import("sys").attr("path").attr("insert")(0, AF_PYTHON_DIR);
    py::exec("import numpy as np\nimport angioforce\nimport angioforce.env\n", *d);
    return d;
  }();
  return *g;
}

// the C++ step the binding calls, on the same scenario as BM_PythonStep
void BM_CppStep(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  af::python::Engine e("straight", {"instrument.n_nodes=" + std::to_string(n)});
  for (int i = 0; i < 200; ++i) e.step(0.001, 0.0);
  for (auto _ : state) {
    e.step(0.001, 0.0);
    benchmark::DoNotOptimize(e.state().report.f_sum);
  }
  state.counters["nodes"] = n;
}

// `sim.step(x, 0.0)` in a Python for loop: what a Python caller pays per step
void BM_PythonStep(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  py::dict& g = globals();
  py::exec("sim = angioforce.Simulation('straight', {'instrument.n_nodes': " + std::to_string(n) +
               "})\nfor _ in range(200): sim.step(0.001, 0.0)\n",
           g);
  const py::object code =
      py::module_::import("builtins")
          .attr("compile")("for _ in range(" + std::to_string(kLoop) + "): sim.step(0.001, 0.0)\n",
                           "<bench>", "exec");
  for (auto _ : state) {
    py::object r = py::reinterpret_steal<py::object>(PyEval_EvalCode(code.ptr(), g.ptr(), g.ptr()));
    if (!r) throw py::error_already_set();
  }
  state.counters["nodes"] = n;
  // seconds per Python step (Time is per loop of kLoop steps)
  state.counters["per_step"] =
      benchmark::Counter(static_cast<double>(kLoop) * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// one NavigationEnv step (control_dt = 12 ms of engine time: 12 engine steps) from Python
void BM_NavigationEnvStep(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  py::dict& g = globals();
  py::exec("env = angioforce.env.NavigationEnv('aortic-arch', {'instrument.n_nodes': " +
               std::to_string(n) + "}, seed=0)\nenv.reset()\nact = np.array([0.02, 0.5])\n",
           g);
  const py::object code = py::module_::import("builtins")
                              .attr("compile")(
                                  "obs, r, term, trunc, info = env.step(act)\n"
                                  "if term or trunc: env.reset()\n",
                                  "<bench>", "exec");
  for (auto _ : state) {
    py::object r = py::reinterpret_steal<py::object>(PyEval_EvalCode(code.ptr(), g.ptr(), g.ptr()));
    if (!r) throw py::error_already_set();
  }
  state.counters["nodes"] = n;
  state.counters["env_steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

// VectorEnv: K = 64 environments of 100-node wires, stepped by `threads` C++ threads
void BM_VectorEnvStep(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  constexpr int kEnvs = 64;
  py::dict& g = globals();
  py::exec("venv = angioforce.env.VectorEnv(" + std::to_string(kEnvs) +
               ", 'aortic-arch', {'instrument.n_nodes': 100}, threads=" + std::to_string(threads) +
               ")\nvenv.reset(seed=0)\nacts = np.tile([0.02, 0.5], (" + std::to_string(kEnvs) +
               ", 1))\n",
           g);
  const py::object code =
      py::module_::import("builtins").attr("compile")("venv.step(acts)\n", "<bench>", "exec");
  for (auto _ : state) {
    py::object r = py::reinterpret_steal<py::object>(PyEval_EvalCode(code.ptr(), g.ptr(), g.ptr()));
    if (!r) throw py::error_already_set();
  }
  state.counters["threads"] = threads;
  state.counters["env_steps_per_s"] =
      benchmark::Counter(static_cast<double>(kEnvs) * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate);
  py::exec("del venv\n", g);
}

// wall-clock time throughout: the threaded benchmarks need it, and the rows compare like with like
BENCHMARK(BM_CppStep)->Arg(3)->Arg(100)->Arg(200)->UseRealTime();
BENCHMARK(BM_PythonStep)->Arg(3)->Arg(100)->Arg(200)->UseRealTime();
BENCHMARK(BM_NavigationEnvStep)->Arg(100)->Arg(200)->UseRealTime();
BENCHMARK(BM_VectorEnvStep)->Arg(1)->Arg(2)->UseRealTime()->MinTime(2.0);

}  // namespace

int main(int argc, char** argv) {
  py::scoped_interpreter interpreter;
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
