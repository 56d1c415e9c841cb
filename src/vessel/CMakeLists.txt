# procedural vessel lumen: centerline tree, tube lumen with a uniform-grid index, phantoms
af_module(vessel SOURCES centerline.cpp tube_lumen.cpp bend_lumen.cpp phantoms.cpp)
