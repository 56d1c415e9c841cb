# Installs the build tree into a fresh temporary prefix and builds examples/ (a C and a C++
# consumer) against that installed tree only: once through find_package(angioforce), once with
# pkg-config; runs both, and checks the library's SONAME.
#   cmake -DBUILD_DIR=... -DSOURCE_DIR=... -DWORK_DIR=... -DGENERATOR=... -DABI=...
#         [-DPRELOAD="libasan.so libstdc++.so"] -P this
# PRELOAD (sanitized builds): the consumers are not sanitized themselves, so they run with the
# sanitizer runtime preloaded to load the sanitized library.
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(last_out "${out}" PARENT_SCOPE)
endfunction()

set(consumer_env)
if(PRELOAD)
  set(consumer_env ${CMAKE_COMMAND} -E env "LD_PRELOAD=${PRELOAD}")
endif()

file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)
run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix} --component angioforce_runtime)
run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix} --component angioforce_dev)

foreach(f include/angioforce/angioforce.h lib/libangioforce.so lib/libangioforce.so.${ABI}
        lib/cmake/angioforce/angioforceConfig.cmake lib/pkgconfig/angioforce.pc)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "not installed: ${prefix}/${f}")
  endif()
endforeach()
run(objdump -p ${prefix}/lib/libangioforce.so)
if(NOT last_out MATCHES "SONAME +libangioforce\\.so\\.${ABI}\n")
  message(FATAL_ERROR "SONAME is not libangioforce.so.${ABI}:\n${last_out}")
endif()

# 1. CMake package; the examples' tree only sees the prefix (no build tree on any path)
run(${CMAKE_COMMAND} -S ${SOURCE_DIR}/examples -B ${WORK_DIR}/examples -G ${GENERATOR}
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)
run(${CMAKE_COMMAND} --build ${WORK_DIR}/examples)
run(${CMAKE_COMMAND} -E chdir ${WORK_DIR} ${consumer_env} ${WORK_DIR}/examples/c_consumer bend 2000)
if(NOT last_out MATCHES "bend: 2000 steps")
  message(FATAL_ERROR "c_consumer said:\n${last_out}")
endif()
run(${CMAKE_COMMAND} -E chdir ${WORK_DIR} ${consumer_env} ${WORK_DIR}/examples/cpp_consumer bend 2000)
if(NOT last_out MATCHES "bend: 2000 steps")
  message(FATAL_ERROR "cpp_consumer said:\n${last_out}")
endif()
message(STATUS "cmake package: ${last_out}")

# 2. pkg-config, as a Makefile user would
set(ENV{PKG_CONFIG_PATH} ${prefix}/lib/pkgconfig)
run(pkg-config --cflags --libs angioforce)
string(STRIP "${last_out}" flags)
separate_arguments(flags UNIX_COMMAND "${flags}")
run(cc -std=c99 -Wall -Werror -o ${WORK_DIR}/c_pkgconfig ${SOURCE_DIR}/examples/c/main.c ${flags}
    -Wl,-rpath,${prefix}/lib)
run(${consumer_env} ${WORK_DIR}/c_pkgconfig bend 100)
if(NOT last_out MATCHES "bend: 100 steps")
  message(FATAL_ERROR "c_pkgconfig said:\n${last_out}")
endif()
message(STATUS "pkg-config: ${last_out}")
