# Small consumers of an INSTALLED angioforce (docs/embedding.md):
#   cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=<install prefix>
#   cmake --build build-examples && build-examples/c_consumer bend 2000
cmake_minimum_required(VERSION 3.16)
project(angioforce_examples LANGUAGES C CXX)
find_package(angioforce 0.1 REQUIRED CONFIG)

add_executable(c_consumer c/main.c)
set_target_properties(c_consumer PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
target_link_libraries(c_consumer PRIVATE angioforce::angioforce)

add_executable(cpp_consumer cpp/main.cpp)
set_target_properties(cpp_consumer PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
target_link_libraries(cpp_consumer PRIVATE angioforce::angioforce)
