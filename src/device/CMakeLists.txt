# Device link: the wire protocol, its transports (serial, UDP, pty), the host-side link with its
# watchdog, and the device emulator. docs/protocol.md.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SERIALPORT REQUIRED IMPORTED_TARGET libserialport)
af_module(device SOURCES protocol.cpp transport.cpp link.cpp emulator.cpp host_link.cpp
          DEPS af_output PkgConfig::SERIALPORT)
