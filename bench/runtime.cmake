af_bench(bench_runtime SOURCES runtime_bench.cpp DEPS af_runtime af_device af_io af_sim)
