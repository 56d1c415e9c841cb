# Tests of the C ABI: a C99 program against angioforce.h and libangioforce.so only (one ctest
# per part), a C++ check that the ABI's steps equal af::simulate bit for bit, the install test
# (examples/ built against an installed prefix) and the C# binding under Mono.
add_executable(capi_test capi_test.c)
set_target_properties(capi_test PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(capi_test PRIVATE -Wall -Wextra -Wpedantic $<$<BOOL:${AF_WERROR}>:-Werror>)
target_compile_definitions(capi_test PRIVATE _POSIX_C_SOURCE=200809L)
target_link_libraries(capi_test PRIVATE angioforce::angioforce m Threads::Threads)
# under -DAF_SANITIZE=ON the ASan runtime must come first in the process: link it in
if(AF_SANITIZE)
  target_link_options(capi_test PRIVATE -fsanitize=address,undefined)
endif()

# Processes that we do not build (Mono, the examples built against an installed prefix) load
# the sanitized libangioforce.so only if the ASan runtime, and libstdc++ before it is
# intercepted, are preloaded; the scripts below apply PRELOAD to those processes only.
set(af_preload "")
if(AF_SANITIZE)
  foreach(lib libasan.so libstdc++.so)
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=${lib}
                    OUTPUT_VARIABLE path OUTPUT_STRIP_TRAILING_WHITESPACE)
    string(APPEND af_preload " ${path}")
  endforeach()
  string(STRIP "${af_preload}" af_preload)
endif()
foreach(part library bad_inputs simulation host_session virtual_session destroy_while_stepping)
  add_test(NAME capi_c.${part} COMMAND capi_test ${part})
  set_tests_properties(capi_c.${part} PROPERTIES TIMEOUT 120 LABELS capi)
endforeach()

af_test(capi_simulate_test SOURCES capi_simulate_test.cpp ../common/alloc_counter.cpp
        DEPS af_capi af_io af_sim LABELS capi)

# install into a temporary prefix, build examples/ against it, run them
add_test(NAME capi_install
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_test
                 -DGENERATOR=${CMAKE_GENERATOR} -DABI=${AF_ABI_VERSION} "-DPRELOAD=${af_preload}"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install_test.cmake)
set_tests_properties(capi_install PROPERTIES TIMEOUT 300 LABELS capi RUN_SERIAL ON)

# the C# binding under Mono; skipped where Mono is not installed
add_test(NAME capi_csharp
         COMMAND ${CMAKE_COMMAND} -DCLI=$<TARGET_FILE:angioforce>
                 -DLIBDIR=$<TARGET_FILE_DIR:af_capi> -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/csharp_test "-DPRELOAD=${af_preload}"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/csharp_test.cmake)
set_tests_properties(capi_csharp PROPERTIES TIMEOUT 300 LABELS capi
                     SKIP_REGULAR_EXPRESSION "SKIP: mono")
