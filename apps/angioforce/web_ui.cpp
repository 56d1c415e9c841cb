// The training view for `angioforce run`: options and a thin owner of the af::web::Server.
#include "web_ui.hpp"

#include <filesystem>
#include <stdexcept>

#include "angioforce/web/server.hpp"

namespace af::cli {
namespace {

class WebUiServer final : public WebUi {
 public:
  WebUiServer(LiveSession& session, web::ServerOptions options)
      : server_(session, std::move(options)) {}
  std::string url() const override {
    const std::string& host = server_.options().host;
    const bool v6 = host.find(':') != std::string::npos;
    return "http://" + (v6 ? "[" + host + "]" : host) + ":" + std::to_string(server_.port()) + "/";
  }
  int n_clients() const override { return server_.stats().clients; }

 private:
  web::Server server_;
};

}  // namespace

void add_web_ui_options(CLI::App& cmd, WebUiOptions& options) {
  cmd.add_option("--listen", options.listen,
                 "training view address host:port (localhost only unless you name another "
                 "address; port 0 picks a free one)")
      ->capture_default_str();
  cmd.add_option("--web-dir", options.asset_dir,
                 "folder the training view's page is served from (default: the build's "
                 "web-dist, or $ANGIOFORCE_WEB_DIR)");
  cmd.add_flag("!--no-web", options.enabled, "do not start the training view");
}

std::unique_ptr<WebUi> start_web_ui(LiveSession& session, const WebUiOptions& options) {
  if (!options.enabled) return nullptr;
  web::ServerOptions so;
  const auto [host, port] = web::parse_listen_address(options.listen);
  so.host = host;
  so.port = port;
  so.asset_dir = options.asset_dir.empty() ? web::default_asset_dir() : options.asset_dir;
  if (!options.asset_dir.empty() && !std::filesystem::is_directory(options.asset_dir))
    throw std::runtime_error("--web-dir " + options.asset_dir + ": not a folder");
  return std::make_unique<WebUiServer>(session, std::move(so));
}

}  // namespace af::cli
