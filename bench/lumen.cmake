# the bend scenario's lumen query: exact arc (BendLumen) against the 2 deg polyline (TubeLumen)
af_bench(bench_lumen SOURCES lumen_bench.cpp DEPS af_vessel)
