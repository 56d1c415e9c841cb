# owned by the fusion module; replaced by af_module(...) once it has sources
add_library(af_fusion INTERFACE)
target_include_directories(af_fusion INTERFACE ${PROJECT_SOURCE_DIR}/include)
