#pragma once
/// The training-view server: HTTP (static assets + a small JSON API) and a WebSocket stream of
/// the live session, on its own thread (Boost.Beast/Asio). It touches the session only through
/// LiveSession's non-blocking calls, so it can never stall the haptic thread; every write is
/// asynchronous, and a client that does not read is disconnected once its queue exceeds a
/// bound or a write makes no progress for `write_timeout` (docs/runtime.md "Web clients").
///
/// HTTP routes (GET and HEAD only):
///   /ws                   WebSocket upgrade (Origin must match Host)
///   /api/state            JSON summary of the newest snapshot
///   /api/metrics          session metrics, JSON (download)
///   /api/metrics.csv      session metrics, CSV (download)
///   /api/stats            server counters (ServerStats)
///   /<path>               a file under the asset folder ("/" = index.html)

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "angioforce/runtime/live.hpp"

namespace af::web {

struct ServerOptions {
  std::string host = "127.0.0.1";  ///< numeric address to bind
  std::uint16_t port = 8080;       ///< 0: an ephemeral port (see Server::port())
  std::string asset_dir;           ///< folder the page is served from
  double stream_hz = 50.0;         ///< [Hz] state frames per second per client, in [1, 250]
  double metrics_hz = 4.0;         ///< [Hz] metrics messages per second per client
  int max_clients = 8;             ///< further WebSocket upgrades get 503
  /// [bytes] largest client message; a larger one closes the connection with code 1009
  std::size_t max_frame_bytes = 4096;
  int max_errors_per_client = 32;  ///< malformed messages before the connection is closed
  /// [s] a client whose pending write (one frame, at most 64 KiB) has not completed for this
  /// long is disconnected: it does not read. In [0.05, 60].
  double write_timeout = 5.0;
};

/// Per-client bounds of what the server queues for a client that reads too slowly; beyond
/// either, the client is disconnected (ServerStats::clients_dropped_slow).
inline constexpr std::size_t kMaxQueuedMessages = 64;
inline constexpr std::size_t kMaxQueuedBytes = std::size_t{64} << 20;  ///< [bytes]

/// Counters, all monotonic except clients.
struct ServerStats {
  std::uint64_t http_requests = 0;
  std::uint64_t http_errors = 0;  ///< 4xx/5xx responses
  std::uint64_t ws_accepted = 0;
  std::uint64_t ws_rejected = 0;        ///< bad Origin, too many clients
  std::uint64_t messages_ok = 0;        ///< client messages accepted
  std::uint64_t messages_rejected = 0;  ///< malformed client messages
  std::uint64_t frames_oversize = 0;    ///< connections closed for a too-large frame
  std::uint64_t commands_dropped = 0;   ///< LiveSession::post returned false
  std::uint64_t state_frames_sent = 0;
  std::uint64_t state_frames_skipped = 0;  ///< slow client: a newer frame replaced an unsent one
  std::uint64_t clients_dropped_slow = 0;  ///< disconnected: queue over its bound or write stuck
  /// [bytes] the most any one client ever had queued (text messages + the pending state frame)
  std::uint64_t max_client_queue_bytes = 0;
  int clients = 0;
};

/// Parses "host:port" (IPv4 or [IPv6]); throws std::invalid_argument naming the text.
std::pair<std::string, std::uint16_t> parse_listen_address(std::string_view text);

/// Maps a request target ("/js/app.js?x=1") to a regular file under `root`, or nullopt when it
/// must not be served: not starting with '/', bad percent-encoding, NUL, backslash, a ".."
/// or "." segment (also when encoded), or a path whose canonical form (symlinks resolved) leaves
/// the canonical root. "/" and folders map to their index.html. Sets `status` to 400 or 404.
std::optional<std::filesystem::path> resolve_asset(const std::filesystem::path& root,
                                                   std::string_view target, int& status);

/// Content-Type for a file name by extension ("application/octet-stream" when unknown).
std::string_view content_type_for(const std::filesystem::path& file);

/// The asset folder compiled in (<build>/web-dist), overridden by $ANGIOFORCE_WEB_DIR.
std::string default_asset_dir();

class Server {
 public:
  /// Binds and listens (throws std::runtime_error naming host:port on failure) and starts the
  /// server thread. `session` must outlive the server.
  Server(LiveSession& session, ServerOptions options);
  ~Server();  ///< stops the thread and closes every connection
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  std::uint16_t port() const noexcept;
  const ServerOptions& options() const noexcept;
  /// Thread-safe copy of the counters.
  ServerStats stats() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace af::web
