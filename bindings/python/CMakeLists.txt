# The Python package `angioforce` (docs/embedding.md, "Python"): the pybind11 module _core and
# the pure-Python files, laid out in build/python/angioforce so that PYTHONPATH=build/python
# imports it, and installed under AF_PYTHON_INSTALL_DIR of the prefix.
set(af_py_dir ${CMAKE_BINARY_DIR}/python/angioforce)

pybind11_add_module(af_python_core MODULE NO_EXTRAS src/module.cpp src/engine.cpp)
target_link_libraries(af_python_core PRIVATE af_options af_io af_sim af_mesh Threads::Threads)
target_include_directories(af_python_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(af_python_core PRIVATE AF_VERSION="${PROJECT_VERSION}")
set_target_properties(af_python_core PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY
                                                                   ${af_py_dir})

# the pure-Python files, copied beside the module whenever they change
set(af_py_sources __init__.py env.py spaces.py)
set(af_py_outputs "")
foreach(f ${af_py_sources})
  add_custom_command(
    OUTPUT ${af_py_dir}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/angioforce/${f}
            ${af_py_dir}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/angioforce/${f}
    VERBATIM)
  list(APPEND af_py_outputs ${af_py_dir}/${f})
endforeach()
add_custom_target(af_python_files ALL DEPENDS ${af_py_outputs})
add_dependencies(af_python_core af_python_files)

# install: <prefix>/lib/pythonX.Y/site-packages/angioforce (override AF_PYTHON_INSTALL_DIR,
# e.g. lib/python3/dist-packages for a Debian /usr install)
include(GNUInstallDirs)
set(AF_PYTHON_INSTALL_DIR
    "${CMAKE_INSTALL_LIBDIR}/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages"
    CACHE STRING "Where the Python package installs, relative to the prefix")
install(TARGETS af_python_core LIBRARY DESTINATION ${AF_PYTHON_INSTALL_DIR}/angioforce
        COMPONENT python)
foreach(f ${af_py_sources})
  install(FILES angioforce/${f} DESTINATION ${AF_PYTHON_INSTALL_DIR}/angioforce COMPONENT python)
endforeach()

# the pytest suite, one ctest test per file; exit 77 (skipped) when numpy or pytest is missing
if(AF_BUILD_TESTS)
  foreach(t simulation env vector install)
    add_test(NAME python.${t}
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tests/run_pytest.py
                     ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_${t}.py)
    set_tests_properties(
      python.${t}
      PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 LABELS python
                 ENVIRONMENT
                 "PYTHONPATH=${CMAKE_BINARY_DIR}/python;AF_CLI=$<TARGET_FILE:angioforce>;AF_SOURCE_DIR=${PROJECT_SOURCE_DIR};AF_BINARY_DIR=${CMAKE_BINARY_DIR};AF_CMAKE=${CMAKE_COMMAND}")
  endforeach()
endif()

# bench_python: the binding's speed, with an embedded interpreter importing build/python
if(AF_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_executable(bench_python ${PROJECT_SOURCE_DIR}/bench/python_bench.cpp src/engine.cpp)
  target_include_directories(bench_python PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(bench_python PRIVATE af_options af_io af_sim af_mesh pybind11::embed
                                             benchmark::benchmark Threads::Threads)
  target_compile_definitions(bench_python PRIVATE AF_PYTHON_DIR="${CMAKE_BINARY_DIR}/python")
  add_dependencies(bench_python af_python_core)
endif()
