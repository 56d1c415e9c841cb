# CT anatomy tests (issue 3).
find_package(pugixml REQUIRED)
af_test(mesh_readers_test SOURCES readers_test.cpp DEPS af_mesh)

# the same reader tests on reader sources compiled with AddressSanitizer + UBSan, part of the
# normal suite (no extra CI step)
af_test(mesh_readers_asan_test SOURCES readers_test.cpp ${AF_MESH_READER_SOURCES}
        DEPS Eigen3::Eigen ${AF_MESH_READER_DEPS})
target_include_directories(mesh_readers_asan_test PRIVATE ${PROJECT_SOURCE_DIR}/include)
target_compile_options(mesh_readers_asan_test PRIVATE -fsanitize=address,undefined
                       -fno-sanitize-recover=all -fno-omit-frame-pointer)
target_link_options(mesh_readers_asan_test PRIVATE -fsanitize=address,undefined)

af_test(mesh_lumen_test SOURCES mesh_lumen_test.cpp ../common/alloc_counter.cpp DEPS af_mesh)

# the engine on CT anatomy: needs the lead's af_sim library (a placeholder INTERFACE target
# until it has sources)
get_target_property(af_sim_type af_sim TYPE)
if(af_sim_type STREQUAL "STATIC_LIBRARY")
  af_test(mesh_engine_test SOURCES engine_test.cpp DEPS af_mesh af_sim)
endif()
