# Install rules of the C ABI library: `cmake --install build --prefix P` gives
#   P/include/angioforce/angioforce.h
#   P/lib/libangioforce.so.<ABI> (+ the .so and versioned names)
#   P/lib/cmake/angioforce/  find_package(angioforce) -> angioforce::angioforce
#   P/lib/pkgconfig/angioforce.pc
# Other parts (the Python package) add their own install() rules beside these; the export
# set `angioforceTargets` belongs to the C library only.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(AF_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/angioforce)
install(TARGETS af_capi EXPORT angioforceTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT angioforce_runtime
                NAMELINK_COMPONENT angioforce_dev
        PUBLIC_HEADER DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/angioforce
                COMPONENT angioforce_dev)
install(EXPORT angioforceTargets NAMESPACE angioforce:: DESTINATION ${AF_CMAKE_DIR}
        COMPONENT angioforce_dev)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/angioforceConfig.cmake.in
                              ${CMAKE_BINARY_DIR}/angioforceConfig.cmake
                              INSTALL_DESTINATION ${AF_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_BINARY_DIR}/angioforceConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/angioforceConfig.cmake
              ${CMAKE_BINARY_DIR}/angioforceConfigVersion.cmake
        DESTINATION ${AF_CMAKE_DIR} COMPONENT angioforce_dev)

# pkg-config: relocatable (prefix relative to the .pc file), since --prefix is chosen at
# install time
file(RELATIVE_PATH AF_PC_UP "/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/")
string(REGEX REPLACE "/$" "" AF_PC_UP "${AF_PC_UP}")
configure_file(${PROJECT_SOURCE_DIR}/cmake/angioforce.pc.in ${CMAKE_BINARY_DIR}/angioforce.pc
               @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/angioforce.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig
        COMPONENT angioforce_dev)
