// web_demo: the training-view server over the fake session of the tests, for developing the
// page and for the browser test when `angioforce run` is not available.
//   web_demo [--listen 127.0.0.1:0] [--web-dir <folder>]
// Prints "listening on http://host:port/" on stdout, then serves until SIGINT/SIGTERM.
#include <csignal>
#include <cstdio>
#include <cstring>
#include <string>

#include "angioforce/web/server.hpp"
#include "fake_session.hpp"

int main(int argc, char** argv) {
  std::string listen = "127.0.0.1:8080";
  std::string dir = af::web::default_asset_dir();
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--listen") == 0)
      listen = argv[i + 1];
    else if (std::strcmp(argv[i], "--web-dir") == 0)
      dir = argv[i + 1];
    else {
      std::fprintf(stderr, "web_demo: error: unknown option %s\n", argv[i]);
      return 1;
    }
  }
  // block the signals before any thread starts, then wait for one
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  try {
    af::test::FakeLiveSession session;
    af::web::ServerOptions opt;
    const auto [host, port] = af::web::parse_listen_address(listen);
    opt.host = host;
    opt.port = port;
    opt.asset_dir = dir;
    af::web::Server server(session, opt);
    std::printf("listening on http://%s:%u/\n", host.c_str(), static_cast<unsigned>(server.port()));
    std::fflush(stdout);
    int sig = 0;
    sigwait(&set, &sig);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "web_demo: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
