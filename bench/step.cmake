af_bench(bench_step SOURCES step_bench.cpp DEPS af_sim af_vessel)
# the insertion-ripple figure (not a timing benchmark): build/bin/cogging_figure <out-dir>
add_executable(cogging_figure cogging_figure.cpp)
target_link_libraries(cogging_figure PRIVATE af_options af_io af_sim af_vessel af_calib af_output)
af_bench(bench_coaxial SOURCES coaxial_bench.cpp DEPS af_sim af_vessel)
