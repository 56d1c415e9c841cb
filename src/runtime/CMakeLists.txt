# owned by the runtime module; replaced by af_module(...) once it has sources
add_library(af_runtime INTERFACE)
target_include_directories(af_runtime INTERFACE ${PROJECT_SOURCE_DIR}/include)
