# owned by the vessel module; replaced by af_module(...) once it has sources
add_library(af_vessel INTERFACE)
target_include_directories(af_vessel INTERFACE ${PROJECT_SOURCE_DIR}/include)
