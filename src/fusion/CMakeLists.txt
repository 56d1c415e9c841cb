af_module(fusion SOURCES fusion.cpp)
