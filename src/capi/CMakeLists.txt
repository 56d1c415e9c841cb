# The C ABI (include/angioforce/angioforce.h) as libangioforce.so: a thin layer over the C++
# modules, which are linked in statically. Only the af_* C functions are exported (version
# script); the SONAME follows AF_ABI_VERSION. In the build tree the target is `af_capi`, alias
# angioforce::angioforce (the CLI executable already owns the target name `angioforce`);
# installed, it is angioforce::angioforce.
file(STRINGS ${PROJECT_SOURCE_DIR}/include/angioforce/angioforce.h af_abi_line
     REGEX "^#define AF_ABI_VERSION [0-9]+")
string(REGEX REPLACE "^#define AF_ABI_VERSION ([0-9]+).*" "\\1" AF_ABI_VERSION "${af_abi_line}")
set(AF_ABI_VERSION ${AF_ABI_VERSION} CACHE INTERNAL "ABI version of angioforce.h")

add_library(af_capi SHARED capi_sim.cpp capi_session.cpp)
add_library(angioforce::angioforce ALIAS af_capi)
target_include_directories(af_capi PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                          $<INSTALL_INTERFACE:include>)
target_link_libraries(af_capi PRIVATE af_options af_io af_sim af_runtime af_device)
target_compile_definitions(af_capi PRIVATE AF_BUILDING_LIBRARY
                           AF_VERSION_STRING="${PROJECT_VERSION}")
target_link_options(af_capi PRIVATE
                    "LINKER:--version-script=${CMAKE_CURRENT_SOURCE_DIR}/angioforce.map"
                    "LINKER:--no-undefined")
set_target_properties(af_capi PROPERTIES
  OUTPUT_NAME angioforce
  EXPORT_NAME angioforce
  VERSION ${PROJECT_VERSION}
  SOVERSION ${AF_ABI_VERSION}
  LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/angioforce.map
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib
  PUBLIC_HEADER ${PROJECT_SOURCE_DIR}/include/angioforce/angioforce.h)
