# owned by the io module; replaced by af_module(...) once it has sources
add_library(af_io INTERFACE)
target_include_directories(af_io INTERFACE ${PROJECT_SOURCE_DIR}/include)
