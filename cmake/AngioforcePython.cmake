# Finds what the Python package (bindings/python) needs: a Python 3 interpreter with its
# development files and pybind11 (Debian: python3-dev, pybind11-dev). Sets AF_PYTHON_FOUND.
# The interpreter defaults to Debian's /usr/bin/python3 (where python3-numpy and python3-pytest
# install); pass -DPython3_EXECUTABLE=... to use another one.
set(AF_PYTHON_FOUND OFF)
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python 3 interpreter for the bindings")
endif()
find_package(Python3 3.8 COMPONENTS Interpreter Development)
if(Python3_FOUND)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(Python3_FOUND AND pybind11_FOUND)
  set(AF_PYTHON_FOUND ON)
  message(STATUS "Python bindings: ${Python3_EXECUTABLE} ${Python3_VERSION}, pybind11 "
                 "${pybind11_VERSION}")
else()
  message(STATUS "Python bindings skipped: needs Python 3 development files and pybind11 "
                 "(Debian: apt-get install python3-dev pybind11-dev)")
endif()
