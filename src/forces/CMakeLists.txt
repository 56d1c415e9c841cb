af_module(forces SOURCES forces.cpp)
