# af_module(NAME SOURCES ... DEPS ...): one static library per module under src/.
function(af_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(af_${name} STATIC ${ARG_SOURCES})
  target_include_directories(af_${name} PUBLIC ${PROJECT_SOURCE_DIR}/include)
  target_link_libraries(af_${name} PUBLIC af_options Eigen3::Eigen ${ARG_DEPS})
  set_target_properties(af_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

# af_test(NAME SOURCES ... DEPS ... [LABELS ...]): one GoogleTest executable, discovered by ctest.
function(af_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE af_options ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    AF_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    AF_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
    AF_BINARY_DIR="${CMAKE_BINARY_DIR}")
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST
    PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${ARG_LABELS}")
endfunction()
