# owned by the sim module; replaced by af_module(...) once it has sources
add_library(af_sim INTERFACE)
target_include_directories(af_sim INTERFACE ${PROJECT_SOURCE_DIR}/include)
