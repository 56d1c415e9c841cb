#pragma once
// The training view of `angioforce run` (issue 6): an HTTP + WebSocket server on its own thread
// that serves the page (built by npm into <build>/web-dist) and streams the live session to it.
// It only calls the non-blocking LiveSession methods, so it never blocks the haptic thread.
//
// Use from a command:
//   af::cli::WebUiOptions web;
//   af::cli::add_web_ui_options(*cmd, web);          // --listen, --web-dir, --no-web
//   ...
//   auto ui = af::cli::start_web_ui(session, web);   // nullptr when --no-web
//   spdlog::info("training view: {}", ui->url());
//   ...                                              // destroying `ui` stops the server
#include <CLI/CLI.hpp>
#include <memory>
#include <string>

#include "angioforce/runtime/live.hpp"

namespace af::cli {

struct WebUiOptions {
  std::string listen = "127.0.0.1:8080";  ///< host:port; port 0 picks a free port
  std::string asset_dir;                  ///< empty: the build's web-dist folder
  bool enabled = true;                    ///< false with --no-web
};

/// A running training-view server. Destroying it stops the server thread (joins it).
class WebUi {
 public:
  virtual ~WebUi() = default;
  /// "http://127.0.0.1:8080/" with the port actually bound.
  virtual std::string url() const = 0;
  /// Clients connected to the WebSocket stream right now.
  virtual int n_clients() const = 0;
};

/// Adds --listen host:port, --web-dir <folder> and --no-web to a subcommand.
void add_web_ui_options(CLI::App& cmd, WebUiOptions& options);

/// Starts the server on its own thread. Returns nullptr when `options.enabled` is false.
/// Throws std::runtime_error naming the address when it cannot listen (bad host:port, port in
/// use). `session` must outlive the returned object.
std::unique_ptr<WebUi> start_web_ui(LiveSession& session, const WebUiOptions& options);

}  // namespace af::cli
