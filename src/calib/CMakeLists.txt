# owned by the calib module; replaced by af_module(...) once it has sources
add_library(af_calib INTERFACE)
target_include_directories(af_calib INTERFACE ${PROJECT_SOURCE_DIR}/include)
