// Python binding speed (docs/embedding.md, "Python", and the README): the same step from C++ and
// from Python (the overhead of a Python step), one NavigationEnv's steps per second (next to
// CathSim's 83 Hz control rate), and VectorEnv with K = 64 on 1 and 2 threads. The interpreter
// is embedded; it imports the package from the build tree (AF_PYTHON_DIR).
#include <benchmark/benchmark.h>
#include <pybind11/embed.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "engine.hpp"

namespace py = pybind11;

namespace {

constexpr int kLoop = 1000;    // Python steps per timed iteration
constexpr int kBatches = 200;  // VectorEnv / NavBatch steps per run, from reset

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

// the same batch from C++ alone (no interpreter): the threads' scaling without Python
void BM_NavBatchStep(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  const int k = static_cast<int>(state.range(1));
  af::python::NavBatch b("aortic-arch", {"instrument.n_nodes=100"}, af::python::NavConfig{}, k,
                         threads);
  const auto n = static_cast<std::size_t>(k);
  std::vector<double> obs(n * af::python::kObsSize), final_obs(obs.size()), reward(n),
      info(n * af::python::kInfoSize), actions(2 * n);
  std::unique_ptr<bool[]> terminated(new bool[n]), truncated(new bool[n]);
  for (std::size_t i = 0; i < n; ++i) actions[2 * i] = 0.02, actions[2 * i + 1] = 0.5;
  b.reset(0, obs.data());
  for (auto _ : state) {
    b.step(actions.data(), obs.data(), final_obs.data(), reward.data(), terminated.get(),
           truncated.get(), info.data());
    benchmark::DoNotOptimize(obs.data());
  }
  state.counters["threads"] = threads;
  state.counters["env_steps_per_s"] =
      benchmark::Counter(static_cast<double>(k) * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate);
}

// wall-clock time throughout: the threaded benchmarks need it, and the rows compare like with like
BENCHMARK(BM_CppStep)->Arg(3)->Arg(100)->Arg(200)->UseRealTime();
BENCHMARK(BM_PythonStep)->Arg(3)->Arg(100)->Arg(200)->UseRealTime();
BENCHMARK(BM_NavigationEnvStep)->Arg(100)->Arg(200)->UseRealTime();
// the thread pool's own cost per batch: wake the worker, share 64 empty items, wait for it
void BM_ThreadPoolHandoff(benchmark::State& state) {
  af::python::ThreadPool pool(static_cast<int>(state.range(0)));
  std::vector<int> hits(64);
  const std::function<void(int)> fn = [&](int i) { hits[static_cast<std::size_t>(i)] = i; };
  for (auto _ : state) {
    pool.parallel_for(64, fn);
    benchmark::DoNotOptimize(hits.data());
  }
  state.counters["threads"] = static_cast<double>(state.range(0));
}

// the batches: the same fixed number of batch steps from reset on 1 and 2 threads, since a batch's
// cost grows along the episode (the wire goes deeper); a time-based count would run more batches,
// deeper, on 2 threads and compare unlike work
BENCHMARK(BM_VectorEnvStep)->Arg(1)->Arg(2)->UseRealTime()->Iterations(kBatches);
BENCHMARK(BM_NavBatchStep)->Args({1, 64})->Args({2, 64})->UseRealTime()->Iterations(kBatches);
BENCHMARK(BM_ThreadPoolHandoff)->Arg(1)->Arg(2)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  py::scoped_interpreter interpreter;
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
