# Our engine vs the MuJoCo reference on the paper's bend experiment (custom main prints the ratio)
af_bench(bench_reference SOURCES reference_bench.cpp DEPS af_reference af_sim af_vessel af_io)
