# CT anatomy benchmarks (issue 3): load+preprocess, distance query, 200-node step, memory.
af_bench(bench_mesh SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/mesh_bench.cpp DEPS af_mesh af_sim)
