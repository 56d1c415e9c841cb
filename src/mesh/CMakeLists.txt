# CT anatomy (issue 3): surface/centerline readers, clean-up, signed distance field, MeshLumen.
find_package(pugixml REQUIRED)
# the reader sources are listed once so that tests/mesh can compile them again with sanitizers
set(AF_MESH_READER_SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/readers.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/vtp.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/surface.cpp
    CACHE INTERNAL "mesh reader sources")
set(AF_MESH_READER_DEPS pugixml::pugixml ZLIB::ZLIB
    CACHE INTERNAL "mesh reader dependencies")
af_module(mesh
  SOURCES readers.cpp vtp.cpp surface.cpp distance.cpp sdf.cpp centerline.cpp mesh_lumen.cpp
          mesh_vessel.cpp
  DEPS af_vessel nlohmann_json::nlohmann_json Threads::Threads ${AF_MESH_READER_DEPS})
