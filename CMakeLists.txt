cmake_minimum_required(VERSION 3.25)
project(angioforce VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(AF_BUILD_TESTS "Build the GoogleTest suite" ON)
option(AF_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(AF_WERROR "Treat warnings as errors" OFF)
option(AF_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(AF_TSAN "Build with ThreadSanitizer (not together with AF_SANITIZE)" OFF)
option(AF_FUZZ "Build only the libFuzzer targets of tests/fuzz (needs clang)" OFF)
if(AF_SANITIZE AND AF_TSAN)
  message(FATAL_ERROR "AF_SANITIZE and AF_TSAN cannot be combined (ASan and TSan exclude each other)")
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)

# project-wide warning and sanitizer settings, applied per target through this interface
add_library(af_options INTERFACE)
target_compile_options(af_options INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       $<$<BOOL:${AF_WERROR}>:-Werror>)
if(AF_SANITIZE)
  # every UBSan finding fails the test that triggers it
  target_compile_options(af_options INTERFACE -fsanitize=address,undefined
                         -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(af_options INTERFACE -fsanitize=address,undefined)
endif()
if(AF_TSAN)
  # -Wno-tsan: GCC warns that Boost.Asio's atomic_thread_fence is invisible to TSan; the
  # warning must not fail a -DAF_WERROR=ON build
  target_compile_options(af_options INTERFACE -fsanitize=thread -fno-omit-frame-pointer
                         $<$<CXX_COMPILER_ID:GNU>:-Wno-tsan>)
  target_link_options(af_options INTERFACE -fsanitize=thread)
endif()
if(AF_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "AF_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++); see tests/fuzz/run_fuzz.sh")
  endif()
  # the libraries are instrumented for coverage and sanitized; the targets link libFuzzer
  target_compile_options(af_options INTERFACE -fsanitize=fuzzer-no-link,address,undefined
                         -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_link_options(af_options INTERFACE -fsanitize=address,undefined)
endif()

include(cmake/AngioforceHelpers.cmake)

add_subdirectory(src)
add_subdirectory(apps)
if(AF_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(AF_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(AF_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
