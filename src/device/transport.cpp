// Serial (libserialport), UDP and raw-fd transports. Opening throws; I/O is non-blocking.
#include "angioforce/device/transport.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <libserialport.h>
#include <netdb.h>
#include <netinet/in.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>

namespace af {
namespace {

std::string errno_text() { return std::strerror(errno); }

void set_nonblocking(int fd) {
  const int fl = fcntl(fd, F_GETFL);
  if (fl < 0 || fcntl(fd, F_SETFL, fl | O_NONBLOCK) < 0)
    throw std::runtime_error("cannot make fd non-blocking: " + errno_text());
}

void make_raw(int fd, const std::string& what) {
  termios tio{};
  if (tcgetattr(fd, &tio) != 0) throw std::runtime_error(what + ": tcgetattr: " + errno_text());
  cfmakeraw(&tio);
  if (tcsetattr(fd, TCSANOW, &tio) != 0)
    throw std::runtime_error(what + ": tcsetattr: " + errno_text());
}

class FdTransport final : public Transport {
 public:
  FdTransport(int fd, std::string desc, int extra_fd = -1)
      : fd_(fd), extra_fd_(extra_fd), desc_(std::move(desc)) {}
  ~FdTransport() override {
    if (fd_ >= 0) ::close(fd_);
    if (extra_fd_ >= 0) ::close(extra_fd_);
  }
  std::ptrdiff_t read(std::uint8_t* buf, std::size_t cap) noexcept override {
    const ssize_t r = ::read(fd_, buf, cap);
    if (r >= 0) return r;
    // EIO on a pty master: no client has the slave open (yet); not an error for us
    return (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR || errno == EIO) ? 0 : -1;
  }
  bool write(const std::uint8_t* buf, std::size_t n) noexcept override {
    const ssize_t w = ::write(fd_, buf, n);
    return w == static_cast<ssize_t>(n);
  }
  int poll_fd() const noexcept override { return fd_; }
  std::string description() const override { return desc_; }

 private:
  int fd_;
  int extra_fd_;
  std::string desc_;
};

class SerialTransport final : public Transport {
 public:
  SerialTransport(const std::string& path, int baud)
      : desc_("serial:" + path + "@" + std::to_string(baud)) {
    auto fail = [&](const char* what) {
      char* msg = sp_last_error_message();
      std::string text =
          std::string("serial port ") + path + ": " + what + ": " + (msg ? msg : "unknown error");
      if (msg) sp_free_error_message(msg);
      if (port_) {
        sp_close(port_);
        sp_free_port(port_);
        port_ = nullptr;
      }
      throw std::runtime_error(text);
    };
    if (sp_get_port_by_name(path.c_str(), &port_) != SP_OK) fail("not found");
    if (sp_open(port_, SP_MODE_READ_WRITE) != SP_OK) fail("cannot open");
    if (sp_set_baudrate(port_, baud) != SP_OK) fail("cannot set baud rate");
    if (sp_set_bits(port_, 8) != SP_OK) fail("cannot set 8 data bits");
    if (sp_set_parity(port_, SP_PARITY_NONE) != SP_OK) fail("cannot set parity");
    if (sp_set_stopbits(port_, 1) != SP_OK) fail("cannot set stop bits");
    // a pseudo-terminal has no modem lines: flow-control setting may fail there, harmlessly
    sp_set_flowcontrol(port_, SP_FLOWCONTROL_NONE);
    if (sp_get_port_handle(port_, &fd_) != SP_OK) fail("no handle");
  }
  ~SerialTransport() override {
    if (port_) {
      sp_close(port_);
      sp_free_port(port_);
    }
  }
  std::ptrdiff_t read(std::uint8_t* buf, std::size_t cap) noexcept override {
    const int r = sp_nonblocking_read(port_, buf, cap);
    return r >= 0 ? r : -1;
  }
  bool write(const std::uint8_t* buf, std::size_t n) noexcept override {
    return sp_nonblocking_write(port_, buf, n) == static_cast<int>(n);
  }
  int poll_fd() const noexcept override { return fd_; }
  std::string description() const override { return desc_; }

 private:
  sp_port* port_ = nullptr;
  int fd_ = -1;
  std::string desc_;
};

// POSIX termios serial port: for ports libserialport does not enumerate (pseudo-terminals,
// some USB adapters); standard baud rates only.
speed_t to_speed(int baud) {
  switch (baud) {
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
    case 230400:
      return B230400;
    case 460800:
      return B460800;
    case 500000:
      return B500000;
    case 921600:
      return B921600;
    case 1000000:
      return B1000000;
    case 1500000:
      return B1500000;
    case 2000000:
      return B2000000;
    case 3000000:
      return B3000000;
    case 4000000:
      return B4000000;
    default:
      return B0;
  }
}

std::unique_ptr<Transport> open_posix_serial(const std::string& path, int baud) {
  const speed_t sp = to_speed(baud);
  if (sp == B0)
    throw std::runtime_error("serial port " + path + ": baud rate " + std::to_string(baud) +
                             " is not a standard rate (libserialport did not find the port)");
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error("serial port " + path + ": cannot open: " + errno_text());
  if (!isatty(fd)) {
    ::close(fd);
    throw std::runtime_error("serial port " + path + ": not a terminal device");
  }
  termios tio{};
  if (tcgetattr(fd, &tio) != 0) {
    const std::string e = errno_text();
    ::close(fd);
    throw std::runtime_error("serial port " + path + ": tcgetattr: " + e);
  }
  cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~static_cast<tcflag_t>(CRTSCTS | CSTOPB);
  cfsetispeed(&tio, sp);
  cfsetospeed(&tio, sp);
  if (tcsetattr(fd, TCSANOW, &tio) != 0) {
    const std::string e = errno_text();
    ::close(fd);
    throw std::runtime_error("serial port " + path + ": tcsetattr: " + e);
  }
  return std::make_unique<FdTransport>(fd, "serial:" + path + "@" + std::to_string(baud));
}

sockaddr_in resolve(const std::string& host, int port) {
  if (port < 0 || port > 65535)
    throw std::invalid_argument("udp port " + std::to_string(port) + " must be in 0..65535");
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  const int rc = getaddrinfo(host.c_str(), nullptr, &hints, &res);
  if (rc != 0 || !res) throw std::runtime_error("udp host '" + host + "': " + gai_strerror(rc));
  sockaddr_in a{};
  std::memcpy(&a, res->ai_addr, sizeof a);
  freeaddrinfo(res);
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  return a;
}

class UdpTransport final : public Transport {
 public:
  UdpTransport(const std::string& host, int port, bool server)
      : server_(server), desc_("udp:" + host + ":" + std::to_string(port)) {
    fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw std::runtime_error("udp socket: " + errno_text());
    const sockaddr_in a = resolve(host, port);
    if (server_) {
      const int one = 1;
      setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
      if (::bind(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
        const std::string e = errno_text();
        ::close(fd_);
        throw std::runtime_error("udp bind " + desc_ + ": " + e);
      }
    } else {
      // a connected socket: send() goes to the device, recv() only accepts its datagrams
      if (::connect(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
        const std::string e = errno_text();
        ::close(fd_);
        throw std::runtime_error("udp connect " + desc_ + ": " + e);
      }
    }
  }
  ~UdpTransport() override { ::close(fd_); }
  std::ptrdiff_t read(std::uint8_t* buf, std::size_t cap) noexcept override {
    // datagrams are concatenated into the byte stream the decoder expects
    std::size_t got = 0;
    while (got < cap) {
      sockaddr_in from{};
      socklen_t fl = sizeof from;
      const ssize_t r =
          ::recvfrom(fd_, buf + got, cap - got, 0, reinterpret_cast<sockaddr*>(&from), &fl);
      if (r < 0) break;  // EAGAIN, or ECONNREFUSED from an ICMP while the peer is down
      if (server_) {
        peer_ = from;
        have_peer_ = true;
      }
      got += static_cast<std::size_t>(r);
    }
    return static_cast<std::ptrdiff_t>(got);
  }
  bool write(const std::uint8_t* buf, std::size_t n) noexcept override {
    if (server_) {
      if (!have_peer_) return false;
      return ::sendto(fd_, buf, n, 0, reinterpret_cast<const sockaddr*>(&peer_), sizeof peer_) ==
             static_cast<ssize_t>(n);
    }
    return ::send(fd_, buf, n, 0) == static_cast<ssize_t>(n);
  }
  int poll_fd() const noexcept override { return fd_; }
  std::string description() const override { return desc_; }
  int local_port() const noexcept {
    sockaddr_in a{};
    socklen_t l = sizeof a;
    if (getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &l) != 0) return -1;
    return ntohs(a.sin_port);
  }

 private:
  int fd_ = -1;
  bool server_;
  bool have_peer_ = false;
  sockaddr_in peer_{};
  std::string desc_;
};

int parse_int(const std::string& s, const std::string& spec, const char* what) {
  std::size_t used = 0;
  int v = 0;
  try {
    v = std::stoi(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != s.size())
    throw std::invalid_argument("device '" + spec + "': " + what + " '" + s +
                                "' is not an integer");
  return v;
}

}  // namespace

std::unique_ptr<Transport> open_serial(const std::string& path, int baud) {
  if (baud <= 0)
    throw std::invalid_argument("serial baud rate " + std::to_string(baud) + " must be > 0");
  // libserialport first; a port it does not enumerate (a pty) through termios
  sp_port* probe = nullptr;
  if (sp_get_port_by_name(path.c_str(), &probe) == SP_OK) {
    sp_free_port(probe);
    return std::make_unique<SerialTransport>(path, baud);
  }
  return open_posix_serial(path, baud);
}

std::unique_ptr<Transport> open_udp_client(const std::string& host, int port) {
  if (port <= 0) throw std::invalid_argument("udp port " + std::to_string(port) + " must be > 0");
  return std::make_unique<UdpTransport>(host, port, false);
}

std::unique_ptr<Transport> open_udp_server(const std::string& host, int port) {
  return std::make_unique<UdpTransport>(host, port, true);
}

std::unique_ptr<Transport> wrap_fd(int fd, std::string description) {
  set_nonblocking(fd);
  return std::make_unique<FdTransport>(fd, std::move(description));
}

std::unique_ptr<Transport> open_pty_master(std::string& slave_path) {
  const int m = posix_openpt(O_RDWR | O_NOCTTY);
  if (m < 0) throw std::runtime_error("posix_openpt: " + errno_text());
  if (grantpt(m) != 0 || unlockpt(m) != 0) {
    const std::string e = errno_text();
    ::close(m);
    throw std::runtime_error("grantpt/unlockpt: " + e);
  }
  char name[128];
  if (ptsname_r(m, name, sizeof name) != 0) {
    const std::string e = errno_text();
    ::close(m);
    throw std::runtime_error("ptsname: " + e);
  }
  slave_path = name;
  // keep a slave fd open (raw mode, so bytes pass unchanged) so the master never reads EIO
  const int s = ::open(name, O_RDWR | O_NOCTTY | O_NONBLOCK);
  if (s < 0) {
    const std::string e = errno_text();
    ::close(m);
    throw std::runtime_error(std::string("open ") + name + ": " + e);
  }
  try {
    make_raw(s, slave_path);
    set_nonblocking(m);
  } catch (...) {
    ::close(s);
    ::close(m);
    throw;
  }
  return std::make_unique<FdTransport>(m, "pty:" + slave_path, s);
}

std::unique_ptr<Transport> open_device_transport(const std::string& spec) {
  if (spec.rfind("serial:", 0) == 0) {
    std::string rest = spec.substr(7);
    int baud = 921600;
    const auto at = rest.rfind('@');
    if (at != std::string::npos) {
      baud = parse_int(rest.substr(at + 1), spec, "baud rate");
      rest = rest.substr(0, at);
    }
    if (rest.empty()) throw std::invalid_argument("device '" + spec + "': empty serial path");
    return open_serial(rest, baud);
  }
  if (spec.rfind("udp:", 0) == 0) {
    const std::string rest = spec.substr(4);
    const auto colon = rest.rfind(':');
    if (colon == std::string::npos || colon == 0)
      throw std::invalid_argument("device '" + spec + "': expected udp:<host>:<port>");
    return open_udp_client(rest.substr(0, colon), parse_int(rest.substr(colon + 1), spec, "port"));
  }
  throw std::invalid_argument("device '" + spec +
                              "': expected virtual, serial:<path>[@baud] or udp:<host>:<port>");
}

int udp_local_port(const Transport& t) noexcept {
  const auto* u = dynamic_cast<const UdpTransport*>(&t);
  return u ? u->local_port() : -1;
}

}  // namespace af
