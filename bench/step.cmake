af_bench(bench_step SOURCES step_bench.cpp DEPS af_sim af_vessel)
