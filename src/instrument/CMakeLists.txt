# owned by the instrument module; replaced by af_module(...) once it has sources
add_library(af_instrument INTERFACE)
target_include_directories(af_instrument INTERFACE ${PROJECT_SOURCE_DIR}/include)
