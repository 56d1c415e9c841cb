#pragma once
/// Byte transports for the device protocol: a serial port (libserialport), UDP (POSIX sockets)
/// and a raw file descriptor (the master side of a pseudo-terminal). All I/O calls are
/// non-blocking, noexcept and allocation-free so the haptic thread may use them; opening a
/// transport is not (it throws std::runtime_error naming the port and the reason).

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace af {

class Transport {
 public:
  virtual ~Transport() = default;
  /// Reads what is available, at most `cap` bytes; returns the count (0: nothing), or -1 on an
  /// error (the port went away). Never blocks.
  virtual std::ptrdiff_t read(std::uint8_t* buf, std::size_t cap) noexcept = 0;
  /// Writes `n` bytes without blocking; false when they could not all be written (counted by
  /// the caller as a dropped transmission).
  virtual bool write(const std::uint8_t* buf, std::size_t n) noexcept = 0;
  /// A file descriptor that becomes readable when bytes arrive (for poll), or -1.
  virtual int poll_fd() const noexcept = 0;
  /// "serial:/dev/ttyUSB0@921600", "udp:127.0.0.1:5000", ...
  virtual std::string description() const = 0;
};

/// Opens a serial port with libserialport: 8 data bits, no parity, 1 stop bit, no flow control.
/// A port libserialport does not enumerate (a pseudo-terminal) is opened with POSIX termios
/// instead (standard baud rates only).
std::unique_ptr<Transport> open_serial(const std::string& path, int baud = 921600);

/// UDP client (the host side): sends to host:port from an ephemeral local port and accepts
/// datagrams only from that peer.
std::unique_ptr<Transport> open_udp_client(const std::string& host, int port);

/// UDP server (the device side, e.g. the emulator): binds host:port and answers the peer that
/// sent the last datagram.
std::unique_ptr<Transport> open_udp_server(const std::string& host, int port);

/// Wraps an open file descriptor (e.g. a pty master) and owns it; sets it non-blocking.
std::unique_ptr<Transport> wrap_fd(int fd, std::string description);

/// A pseudo-terminal pair in raw mode: the master is returned as a transport, the slave path
/// (/dev/pts/N) in `slave_path`. The slave is kept open inside the transport so that the
/// master does not see a hang-up before a client opens the slave.
std::unique_ptr<Transport> open_pty_master(std::string& slave_path);

/// Parses a device spec: "serial:<path>[@baud]" or "udp:<host>:<port>" (host side).
/// Throws std::invalid_argument naming the spec.
std::unique_ptr<Transport> open_device_transport(const std::string& spec);

/// The UDP local port a transport from open_udp_server/open_udp_client is bound to, else -1.
int udp_local_port(const Transport& t) noexcept;

}  // namespace af
