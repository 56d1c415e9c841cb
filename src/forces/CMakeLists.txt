# owned by the forces module; replaced by af_module(...) once it has sources
add_library(af_forces INTERFACE)
target_include_directories(af_forces INTERFACE ${PROJECT_SOURCE_DIR}/include)
