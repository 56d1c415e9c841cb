# One benchmark program per topic; each owner adds its own file here.
function(af_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE af_options ${ARG_DEPS} benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE AF_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             AF_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
endfunction()
foreach(b step mesh reference runtime capi lumen)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${b}.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/${b}.cmake)
  endif()
endforeach()
