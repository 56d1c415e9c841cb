# Reference engine (MuJoCo 2.2, C API). Debian's mujocoConfig.cmake points at a missing
# /usr/include/libqhull_r, so find_package(mujoco) fails: locate the header and library directly.
find_path(AF_MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
find_library(AF_MUJOCO_LIBRARY mujoco REQUIRED)
af_module(reference SOURCES mjcf.cpp reference.cpp DEPS af_sim af_vessel af_forces)
# private: nothing that uses af_reference needs MuJoCo's headers
target_include_directories(af_reference PRIVATE ${AF_MUJOCO_INCLUDE_DIR})
target_link_libraries(af_reference PRIVATE ${AF_MUJOCO_LIBRARY})
