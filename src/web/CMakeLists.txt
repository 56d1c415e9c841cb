# owned by the web module; replaced by af_module(...) once it has sources
add_library(af_web INTERFACE)
target_include_directories(af_web INTERFACE ${PROJECT_SOURCE_DIR}/include)
