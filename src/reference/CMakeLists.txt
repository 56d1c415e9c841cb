# owned by the reference module; replaced by af_module(...) once it has sources
add_library(af_reference INTERFACE)
target_include_directories(af_reference INTERFACE ${PROJECT_SOURCE_DIR}/include)
