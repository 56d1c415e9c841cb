af_bench(bench_capi SOURCES capi_bench.cpp DEPS af_capi af_io af_sim)
