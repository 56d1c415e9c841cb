# libFuzzer targets, one per input a user or a network peer controls (docs/testing.md).
# Two modes:
# - AF_FUZZ=ON (a clang build of its own, made by run_fuzz.sh): the fuzz_* executables;
# - the normal build: ctest entries that make that build (fuzz_build) and give each target a
#   short run (AF_FUZZ_SECONDS); they skip without clang or its libFuzzer runtime.
set(AF_FUZZ_TARGETS stl obj vtp scenario trajectory trace weights recording web_message)

if(AF_FUZZ)
  add_custom_target(fuzz_all)
  function(af_fuzz name)
    cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
    add_executable(fuzz_${name} fuzz_${name}.cpp ${ARG_SOURCES})
    target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR}/include)
    target_link_libraries(fuzz_${name} PRIVATE af_options ${ARG_DEPS})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    add_dependencies(fuzz_all fuzz_${name})
  endfunction()
  af_fuzz(stl DEPS af_mesh)
  af_fuzz(obj DEPS af_mesh)
  af_fuzz(vtp DEPS af_mesh)
  af_fuzz(scenario DEPS af_io)
  af_fuzz(trajectory DEPS af_io)
  af_fuzz(trace DEPS af_io)
  af_fuzz(weights DEPS af_io)
  af_fuzz(recording DEPS af_runtime ZLIB::ZLIB)
  # the decoder alone: af_web's server would pull Boost.Beast into the fuzz build
  af_fuzz(web_message SOURCES ${PROJECT_SOURCE_DIR}/src/web/protocol.cpp
          DEPS Eigen3::Eigen nlohmann_json::nlohmann_json)
  return()
endif()

set(AF_FUZZ_SECONDS 20 CACHE STRING "seconds of fuzzing per target in the normal test suite")
set(af_fuzz_dir ${CMAKE_BINARY_DIR}/fuzz-build)
add_test(NAME fuzz_build
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.sh ${PROJECT_SOURCE_DIR} ${af_fuzz_dir} build)
set_tests_properties(fuzz_build PROPERTIES TIMEOUT 1800 LABELS fuzz FIXTURES_SETUP af_fuzz
                     SKIP_REGULAR_EXPRESSION "SKIP:")
foreach(t ${AF_FUZZ_TARGETS})
  add_test(NAME fuzz_${t}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.sh ${PROJECT_SOURCE_DIR} ${af_fuzz_dir}
                   run ${AF_FUZZ_SECONDS} ${t})
  set_tests_properties(fuzz_${t} PROPERTIES TIMEOUT 300 LABELS fuzz FIXTURES_REQUIRED af_fuzz
                       SKIP_REGULAR_EXPRESSION "SKIP:")
endforeach()
