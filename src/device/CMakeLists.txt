# owned by the device module; replaced by af_module(...) once it has sources
add_library(af_device INTERFACE)
target_include_directories(af_device INTERFACE ${PROJECT_SOURCE_DIR}/include)
