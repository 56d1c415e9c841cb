// The training-view server (Boost.Beast over Asio, C++20 coroutines, one I/O thread).
//
// Threads: the constructor starts one thread that runs the io_context; every handler below
// runs on it, so the per-client state needs no lock. The haptic thread is touched only through
// LiveSession's non-blocking calls, at most once per stream tick (read_snapshot, metrics) or
// once per accepted client message (post). Writes are asynchronous; what waits for a client is
// bounded (kMaxQueuedMessages, kMaxQueuedBytes, write_timeout), and a client beyond a bound is
// disconnected, so a peer that never reads costs a bounded amount of memory and nothing else.
#include "angioforce/web/server.hpp"

#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <chrono>
#include <deque>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>

#include "angioforce/web/protocol.hpp"

namespace af::web {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using Clock = std::chrono::steady_clock;
using Request = http::request<http::string_body>;
using Response = http::response<http::string_body>;

struct Counters {
  std::atomic<std::uint64_t> http_requests{0}, http_errors{0}, ws_accepted{0}, ws_rejected{0},
      messages_ok{0}, messages_rejected{0}, frames_oversize{0}, commands_dropped{0},
      state_frames_sent{0}, state_frames_skipped{0}, clients_dropped_slow{0},
      max_client_queue_bytes{0};
  std::atomic<int> clients{0};
};

// One WebSocket client. Shared between its reader and writer coroutines and the stream
// broadcaster: shared_ptr because asynchronous operations outlive any single owner.
struct Client {
  explicit Client(tcp::socket socket)
      : ws(std::move(socket)), wake(ws.get_executor(), Clock::time_point::max()) {}
  websocket::stream<beast::tcp_stream> ws;
  asio::steady_timer wake;                              // cancelled to wake the writer
  std::deque<std::shared_ptr<const std::string>> text;  // JSON messages, in order
  std::shared_ptr<const std::string> state;             // newest state frame not yet sent
  std::size_t queued_bytes = 0;                         // text + state waiting to be sent
  bool writing = false;                                 // a frame write is pending
  Clock::time_point write_started;                      // ... since then
  bool closing = false;
  websocket::close_reason close_reason;
  std::uint64_t n_errors = 0;
  bool keys_held = false;  // a "keys" message with some key down was the last one accepted
  void notify() { wake.cancel(); }
};

constexpr std::size_t kFragmentBytes = 64 * 1024;  // text messages go out in frames of this size

}  // namespace

struct Server::Impl {
  Impl(LiveSession& s, ServerOptions o) : session(s), opt(std::move(o)) {}

  LiveSession& session;
  ServerOptions opt;
  Counters counters;
  std::vector<std::string> scenarios;
  std::uint16_t bound_port = 0;
  bool loopback = true;  // bound to a loopback address
  std::unique_ptr<asio::io_context> ioc = std::make_unique<asio::io_context>(1);
  std::unique_ptr<tcp::acceptor> acceptor;
  std::unique_ptr<asio::steady_timer> stream_timer;
  std::thread thread;

  // I/O thread only
  std::vector<std::weak_ptr<Client>> clients;
  std::unique_ptr<Snapshot> snap = std::make_unique<Snapshot>();
  bool have_snapshot = false;
  std::shared_ptr<const std::string> scene_msg;
  std::uint64_t scene_generation = 0;
  std::string scene_name;
  RunState last_run = RunState::kRunning;

  void start();
  void shutdown();
  asio::awaitable<void> accept_loop();
  asio::awaitable<void> stream_loop();
  asio::awaitable<void> http_session(tcp::socket socket);
  asio::awaitable<void> ws_reader(std::shared_ptr<Client> c);
  asio::awaitable<void> ws_writer(std::shared_ptr<Client> c);
  Response handle_http(const Request& req);
  bool host_allowed(std::string_view host) const;
  void handle_client_text(Client& c, std::string_view text);
  void reject_client_message(Client& c, std::string_view why);
  void refresh_scene();
  /// Queues a text message; a client over its bounds is disconnected instead (false).
  bool push_text(Client& c, std::shared_ptr<const std::string> msg);
  /// Replaces the client's pending state frame (a slow client keeps only the newest).
  void set_state(Client& c, std::shared_ptr<const std::string> msg);
  /// Disconnects a client that does not keep up: closes its socket, which also aborts a
  /// pending write.
  void drop_slow(Client& c);
  void note_queue(const Client& c);
  ServerStats stats() const noexcept;
  template <class F>
  void for_each_client(F&& f);
};

namespace {

Response make_response(const Request& req, http::status status, std::string body,
                       std::string_view type) {
  Response res{status, req.version()};
  res.set(http::field::server, "angioforce");
  res.set(http::field::content_type, beast::string_view(type.data(), type.size()));
  res.set(http::field::cache_control, "no-store");
  res.set("X-Content-Type-Options", "nosniff");
  res.set("Content-Security-Policy",
          "default-src 'self'; connect-src 'self'; img-src 'self' data: blob:; "
          "style-src 'self' 'unsafe-inline'; object-src 'none'; base-uri 'none'; "
          "frame-ancestors 'none'");
  res.keep_alive(req.keep_alive());
  const std::size_t n = body.size();
  if (req.method() != http::verb::head) res.body() = std::move(body);
  res.content_length(n);
  return res;
}

Response error_response(const Request& req, http::status status, std::string_view what) {
  return make_response(req, status,
                       std::to_string(static_cast<int>(status)) + " " +
                           std::string(http::obsolete_reason(status)) + ": " + std::string(what) +
                           "\n",
                       "text/plain; charset=utf-8");
}

bool read_file(const std::filesystem::path& p, std::string& out) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return false;
  out.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return !in.bad();
}

}  // namespace

ServerStats Server::Impl::stats() const noexcept {
  ServerStats s;
  s.http_requests = counters.http_requests;
  s.http_errors = counters.http_errors;
  s.ws_accepted = counters.ws_accepted;
  s.ws_rejected = counters.ws_rejected;
  s.messages_ok = counters.messages_ok;
  s.messages_rejected = counters.messages_rejected;
  s.frames_oversize = counters.frames_oversize;
  s.commands_dropped = counters.commands_dropped;
  s.state_frames_sent = counters.state_frames_sent;
  s.state_frames_skipped = counters.state_frames_skipped;
  s.clients_dropped_slow = counters.clients_dropped_slow;
  s.max_client_queue_bytes = counters.max_client_queue_bytes;
  s.clients = counters.clients;
  return s;
}

template <class F>
void Server::Impl::for_each_client(F&& f) {
  std::erase_if(clients, [](const std::weak_ptr<Client>& w) { return w.expired(); });
  for (auto& w : clients) {
    if (auto c = w.lock(); c && !c->closing) f(*c);
  }
}

void Server::Impl::start() {
  scenarios = session.scenario_names();

  // bind before the thread starts so that errors reach the caller
  boost::system::error_code ec;
  const auto address = asio::ip::make_address(opt.host, ec);
  if (ec)
    throw std::runtime_error("web: cannot listen on " + opt.host + ":" + std::to_string(opt.port) +
                             ": bad address (" + ec.message() + ")");
  const tcp::endpoint endpoint(address, opt.port);
  acceptor = std::make_unique<tcp::acceptor>(*ioc);
  auto fail = [&](const char* step) {
    throw std::runtime_error("web: cannot listen on " + opt.host + ":" + std::to_string(opt.port) +
                             ": " + step + " failed (" + ec.message() + ")");
  };
  if (acceptor->open(endpoint.protocol(), ec)) fail("open");
  if (acceptor->set_option(asio::socket_base::reuse_address(true), ec)) fail("setsockopt");
  if (acceptor->bind(endpoint, ec)) fail("bind");
  if (acceptor->listen(asio::socket_base::max_listen_connections, ec)) fail("listen");
  bound_port = acceptor->local_endpoint().port();
  loopback = address.is_loopback();
  stream_timer = std::make_unique<asio::steady_timer>(*ioc);

  asio::co_spawn(*ioc, accept_loop(), asio::detached);
  asio::co_spawn(*ioc, stream_loop(), asio::detached);
  thread = std::thread([this] { ioc->run(); });
}

void Server::Impl::shutdown() {
  if (!thread.joinable()) return;
  // on the I/O thread: stop accepting, tell every page that the session is over (final
  // metrics) and close politely; whatever is still open after 300 ms is abandoned
  asio::post(*ioc, [this] {
    boost::system::error_code ec;
    acceptor->close(ec);
    stream_timer->cancel();
    std::shared_ptr<const std::string> bye;
    for (auto& w : clients) {
      auto c = w.lock();
      if (!c || c->closing) continue;
      if (!bye)
        bye = std::make_shared<const std::string>(
            encode_metrics(session.metrics(), RunState::kStopped));
      if (!push_text(*c, bye)) continue;
      c->closing = true;
      c->close_reason = websocket::close_reason(websocket::close_code::going_away, "session ended");
      c->notify();
    }
  });
  const auto deadline = Clock::now() + std::chrono::milliseconds(300);
  while (!ioc->stopped() && Clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ioc->stop();
  thread.join();
  // destroy pending handlers (and their sockets) while the rest of Impl is still alive
  acceptor.reset();
  stream_timer.reset();
  ioc.reset();
}

bool Server::Impl::host_allowed(std::string_view host) const {
  // DNS-rebinding guard: a server bound to loopback answers only to loopback names
  if (!loopback) return true;
  const std::string port = ":" + std::to_string(bound_port);
  for (const char* name : {"127.0.0.1", "localhost", "[::1]"}) {
    if (host == std::string(name) + port) return true;
  }
  return host == opt.host + port;
}

asio::awaitable<void> Server::Impl::accept_loop() {
  for (;;) {
    boost::system::error_code ec;
    tcp::socket socket =
        co_await acceptor->async_accept(asio::redirect_error(asio::use_awaitable, ec));
    if (ec) {
      if (!acceptor->is_open()) co_return;
      continue;  // e.g. too many open files: keep accepting
    }
    asio::co_spawn(*ioc, http_session(std::move(socket)), asio::detached);
  }
}

asio::awaitable<void> Server::Impl::http_session(tcp::socket socket) {
  beast::tcp_stream stream(std::move(socket));
  beast::flat_buffer buffer;
  for (;;) {
    // read one request with small limits (nothing the page sends has a body)
    http::request_parser<http::string_body> parser;
    parser.header_limit(8 * 1024);
    parser.body_limit(4 * 1024);
    stream.expires_after(std::chrono::seconds(30));
    boost::system::error_code ec;
    co_await http::async_read(stream, buffer, parser,
                              asio::redirect_error(asio::use_awaitable, ec));
    if (ec == http::error::end_of_stream || ec == beast::error::timeout ||
        ec == asio::error::operation_aborted || ec == asio::error::connection_reset)
      break;
    if (ec) {
      // a malformed request gets one 400 and the connection is closed
      counters.http_requests++;
      counters.http_errors++;
      Request dummy;
      dummy.version(11);
      dummy.keep_alive(false);
      Response res = error_response(dummy, http::status::bad_request, ec.message());
      res.keep_alive(false);
      co_await http::async_write(stream, res, asio::redirect_error(asio::use_awaitable, ec));
      break;
    }
    Request req = parser.release();
    counters.http_requests++;

    // WebSocket upgrade on /ws
    const std::string_view target(req.target().data(), req.target().size());
    const std::string_view path = target.substr(0, target.find('?'));
    if (websocket::is_upgrade(req)) {
      const std::string_view host(req[http::field::host].data(), req[http::field::host].size());
      const std::string_view origin(req[http::field::origin].data(),
                                    req[http::field::origin].size());
      const char* refusal = nullptr;
      http::status refusal_status = http::status::forbidden;
      if (path != "/ws") {
        refusal = "no WebSocket endpoint here (use /ws)";
        refusal_status = http::status::not_found;
      } else if (!host_allowed(host)) {
        refusal = "unexpected Host header";
      } else if (!origin.empty() && origin != "http://" + std::string(host)) {
        // cross-site WebSocket hijacking guard: another site's page may not drive the device
        refusal = "Origin does not match Host";
      } else if (counters.clients.load() >= opt.max_clients) {
        refusal = "too many clients";
        refusal_status = http::status::service_unavailable;
      }
      if (refusal) {
        counters.ws_rejected++;
        counters.http_errors++;
        Response res = error_response(req, refusal_status, refusal);
        res.keep_alive(false);
        co_await http::async_write(stream, res, asio::redirect_error(asio::use_awaitable, ec));
        break;
      }

      // accept and hand the connection to a reader and a writer coroutine
      auto c = std::make_shared<Client>(stream.release_socket());
      c->ws.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
      c->ws.set_option(websocket::stream_base::decorator(
          [](websocket::response_type& r) { r.set(http::field::server, "angioforce"); }));
      c->ws.read_message_max(std::max<std::size_t>(opt.max_frame_bytes, 1) * 256);
      co_await c->ws.async_accept(req, asio::redirect_error(asio::use_awaitable, ec));
      if (ec) co_return;
      counters.ws_accepted++;
      counters.clients++;
      clients.push_back(c);
      push_text(*c, std::make_shared<const std::string>(encode_hello(scenarios, opt.stream_hz)));
      if (scene_msg) push_text(*c, scene_msg);
      asio::co_spawn(*ioc, ws_writer(c), asio::detached);
      asio::co_spawn(*ioc, ws_reader(c), asio::detached);
      co_return;
    }

    // plain HTTP
    Response res = handle_http(req);
    if (res.result_int() >= 400) counters.http_errors++;
    const bool keep = res.keep_alive();
    co_await http::async_write(stream, res, asio::redirect_error(asio::use_awaitable, ec));
    if (ec || !keep) break;
  }
  boost::system::error_code ignored;
  stream.socket().shutdown(tcp::socket::shutdown_send, ignored);
}

Response Server::Impl::handle_http(const Request& req) {
  const std::string_view host(req[http::field::host].data(), req[http::field::host].size());
  if (!host_allowed(host)) return error_response(req, http::status::forbidden, "unexpected Host");
  if (req.method() != http::verb::get && req.method() != http::verb::head) {
    Response res = error_response(req, http::status::method_not_allowed, "only GET and HEAD");
    res.set(http::field::allow, "GET, HEAD");
    return res;
  }
  const std::string_view target(req.target().data(), req.target().size());
  const std::string_view path = target.substr(0, target.find_first_of("?#"));

  // JSON API
  if (path.starts_with("/api/")) {
    if (path == "/api/state") {
      Snapshot& s = *snap;  // I/O thread only
      if (!session.read_snapshot(s))
        return error_response(req, http::status::service_unavailable, "no snapshot yet");
      return make_response(req, http::status::ok, state_summary_json(s), "application/json");
    }
    if (path == "/api/metrics" || path == "/api/metrics.csv") {
      const bool csv = path.ends_with(".csv");
      const SessionMetrics m = session.metrics();
      const auto scene = session.scene();
      const std::string name = scene ? scene->scenario_name : std::string();
      Response res =
          csv ? make_response(req, http::status::ok, metrics_csv(m, name), "text/csv")
              : make_response(req, http::status::ok, metrics_json(m, name), "application/json");
      res.set(http::field::content_disposition,
              csv ? "attachment; filename=\"session-metrics.csv\""
                  : "attachment; filename=\"session-metrics.json\"");
      return res;
    }
    if (path == "/api/stats") {
      const ServerStats st = stats();
      const nlohmann::json j{{"http_requests", st.http_requests},
                             {"http_errors", st.http_errors},
                             {"ws_accepted", st.ws_accepted},
                             {"ws_rejected", st.ws_rejected},
                             {"messages_ok", st.messages_ok},
                             {"messages_rejected", st.messages_rejected},
                             {"frames_oversize", st.frames_oversize},
                             {"commands_dropped", st.commands_dropped},
                             {"state_frames_sent", st.state_frames_sent},
                             {"state_frames_skipped", st.state_frames_skipped},
                             {"clients_dropped_slow", st.clients_dropped_slow},
                             {"max_client_queue_bytes", st.max_client_queue_bytes},
                             {"clients", st.clients}};
      return make_response(req, http::status::ok, j.dump(), "application/json");
    }
    return error_response(req, http::status::not_found, "no such API endpoint");
  }

  // static assets
  int status = 404;
  const auto file = resolve_asset(opt.asset_dir, target, status);
  if (!file) {
    if (status == 404 && (path == "/" || path == "/index.html") &&
        !std::filesystem::exists(std::filesystem::path(opt.asset_dir) / "index.html"))
      return error_response(req, http::status::not_found,
                            "the training view is not built (cmake --build <build> --target "
                            "web_assets), or --web-dir points elsewhere: " +
                                opt.asset_dir);
    return error_response(req, status == 400 ? http::status::bad_request : http::status::not_found,
                          status == 400 ? "bad path" : "not found");
  }
  std::string body;
  if (!read_file(*file, body))
    return error_response(req, http::status::internal_server_error, "cannot read the file");
  Response res = make_response(req, http::status::ok, std::move(body), content_type_for(*file));
  res.set(http::field::cache_control, "no-cache");
  return res;
}

void Server::Impl::reject_client_message(Client& c, std::string_view why) {
  counters.messages_rejected++;
  c.n_errors++;
  if (c.text.size() < kMaxQueuedMessages / 2)
    push_text(c, std::make_shared<const std::string>(encode_error(why, c.n_errors)));
  if (c.n_errors >= static_cast<std::uint64_t>(opt.max_errors_per_client) && !c.closing) {
    c.closing = true;
    c.close_reason =
        websocket::close_reason(websocket::close_code::policy_error, "too many malformed messages");
    c.notify();
  }
}

void Server::Impl::handle_client_text(Client& c, std::string_view text) {
  std::string error;
  const auto msg = decode_client_message(text, scenarios, error);
  if (!msg) {
    reject_client_message(c, error);
    return;
  }
  counters.messages_ok++;
  if (msg->kind == ClientMessage::Kind::kPing) {
    push_text(c, std::make_shared<const std::string>(R"({"type":"pong"})"));
    return;
  }
  const bool queued = session.post(msg->command);
  if (!queued) counters.commands_dropped++;
  if (msg->command.type == UiCommand::Type::kKeys) {
    const auto& k = msg->command;
    c.keys_held = k.push || k.pull || k.rotate_ccw || k.rotate_cw;
    // key messages come many per second: acknowledge only a dropped one
    if (queued) return;
  }
  // the page reports its imaging totals a few times a second: the same
  if (msg->command.type == UiCommand::Type::kImaging && queued) return;
  push_text(c, std::make_shared<const std::string>(encode_ack(msg->name, queued)));
}

asio::awaitable<void> Server::Impl::ws_reader(std::shared_ptr<Client> c) {
  beast::flat_buffer buffer;
  for (;;) {
    // read one message in pieces so that an oversize one is caught by our own limit and
    // answered with a close frame (Beast's read_message_max stays as a backstop: its failure
    // path tears the TCP connection down without a reliable close handshake)
    boost::system::error_code ec;
    buffer.clear();
    bool too_big = false;
    do {
      co_await c->ws.async_read_some(buffer, 1024, asio::redirect_error(asio::use_awaitable, ec));
      if (ec) break;
      too_big = buffer.size() > opt.max_frame_bytes;
    } while (!too_big && !c->ws.is_message_done());
    if (too_big || ec == websocket::error::message_too_big) {
      counters.frames_oversize++;
      counters.messages_rejected++;
      if (!ec) {
        c->closing = true;
        c->close_reason = websocket::close_reason(
            websocket::close_code::too_big,
            "message larger than " + std::to_string(opt.max_frame_bytes) + " bytes");
      }
      break;
    }
    if (ec) break;
    if (!c->ws.got_text()) {
      reject_client_message(*c, "binary messages are not accepted; send JSON text");
    } else {
      const auto data = buffer.cdata();
      handle_client_text(*c, std::string_view(static_cast<const char*>(data.data()), data.size()));
    }
    if (c->closing) break;
  }

  // a client that leaves with a key held must not keep driving the virtual device
  if (c->keys_held) {
    UiCommand release{};
    release.type = UiCommand::Type::kKeys;
    if (!session.post(release)) counters.commands_dropped++;
    c->keys_held = false;
  }
  c->closing = true;
  c->notify();
}

asio::awaitable<void> Server::Impl::ws_writer(std::shared_ptr<Client> c) {
  boost::system::error_code ec;
  for (;;) {
    // sleep until there is something to send
    while (!c->closing && c->text.empty() && !c->state) {
      c->wake.expires_at(Clock::time_point::max());
      co_await c->wake.async_wait(asio::redirect_error(asio::use_awaitable, ec));
    }
    // on a deliberate close, flush the queued replies (the error that explains it) first
    if (c->closing && (c->text.empty() || c->close_reason.code == websocket::close_code::none))
      break;
    if (!c->text.empty()) {
      const auto msg = c->text.front();
      c->text.pop_front();
      // in frames of at most kFragmentBytes, each under the write timeout, so that a large
      // scene to a slow but reading client is not mistaken for a client that does not read
      c->ws.text(true);
      std::size_t off = 0;
      do {
        const std::size_t n = std::min(kFragmentBytes, msg->size() - off);
        c->writing = true;
        c->write_started = Clock::now();
        co_await c->ws.async_write_some(off + n == msg->size(), asio::buffer(msg->data() + off, n),
                                        asio::redirect_error(asio::use_awaitable, ec));
        c->writing = false;
        off += n;
      } while (!ec && off < msg->size());
      c->queued_bytes -= std::min(c->queued_bytes, msg->size());
    } else {
      const auto msg = std::move(c->state);
      c->state.reset();
      c->queued_bytes -= std::min(c->queued_bytes, msg->size());
      c->ws.binary(true);
      c->writing = true;
      c->write_started = Clock::now();
      co_await c->ws.async_write(asio::buffer(*msg), asio::redirect_error(asio::use_awaitable, ec));
      c->writing = false;
      if (!ec) counters.state_frames_sent++;
    }
    if (ec) break;
  }
  // close politely when we chose to, then count the client out
  if (c->close_reason.code != websocket::close_code::none && c->ws.is_open()) {
    c->writing = true;  // (a peer that does not read the close frame is dropped too)
    c->write_started = Clock::now();
    co_await c->ws.async_close(c->close_reason, asio::redirect_error(asio::use_awaitable, ec));
    c->writing = false;
  }
  c->closing = true;
  boost::system::error_code ignored;
  beast::get_lowest_layer(c->ws).socket().close(ignored);
  counters.clients--;
}

void Server::Impl::refresh_scene() {
  const auto scene = session.scene();
  if (!scene) return;
  scene_generation = std::max(scene->generation, snap->scene_generation);
  scene_name = scene->scenario_name;
  scene_msg = std::make_shared<const std::string>(encode_scene(*scene));
  for_each_client([&](Client& c) { push_text(c, scene_msg); });
}

void Server::Impl::note_queue(const Client& c) {
  if (c.queued_bytes > counters.max_client_queue_bytes.load(std::memory_order_relaxed))
    counters.max_client_queue_bytes.store(c.queued_bytes, std::memory_order_relaxed);
}

bool Server::Impl::push_text(Client& c, std::shared_ptr<const std::string> msg) {
  if (c.closing) return false;
  // over a bound: this client does not keep up (one message larger than the byte bound still
  // goes to a client that has nothing else queued)
  if (c.text.size() >= kMaxQueuedMessages ||
      (!c.text.empty() && c.queued_bytes + msg->size() > kMaxQueuedBytes)) {
    drop_slow(c);
    return false;
  }
  c.queued_bytes += msg->size();
  c.text.push_back(std::move(msg));
  note_queue(c);
  c.notify();
  return true;
}

void Server::Impl::set_state(Client& c, std::shared_ptr<const std::string> msg) {
  if (c.state) {
    counters.state_frames_skipped++;  // slow client: keep only the newest
    c.queued_bytes -= std::min(c.queued_bytes, c.state->size());
  }
  c.queued_bytes += msg->size();
  c.state = std::move(msg);
  note_queue(c);
  c.notify();
}

void Server::Impl::drop_slow(Client& c) {
  if (!c.closing) counters.clients_dropped_slow++;
  c.closing = true;
  c.close_reason = {};
  c.text.clear();
  c.state.reset();
  c.queued_bytes = 0;
  boost::system::error_code ignored;
  beast::get_lowest_layer(c.ws).socket().close(ignored);
  c.notify();
}

asio::awaitable<void> Server::Impl::stream_loop() {
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(1.0 / std::clamp(opt.stream_hz, 1.0, 250.0)));
  const auto write_timeout =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(opt.write_timeout));
  const int metrics_every = std::max(
      1, static_cast<int>(std::lround(opt.stream_hz / std::clamp(opt.metrics_hz, 0.1, 50.0))));
  auto next = Clock::now();
  for (long n = 0;; ++n) {
    // absolute schedule: a late tick does not shift the next ones
    next += period;
    if (next < Clock::now()) next = Clock::now();
    stream_timer->expires_at(next);
    boost::system::error_code ec;
    co_await stream_timer->async_wait(asio::redirect_error(asio::use_awaitable, ec));
    if (!acceptor->is_open()) co_return;
    std::erase_if(clients, [](const std::weak_ptr<Client>& w) { return w.expired(); });
    if (clients.empty()) continue;  // nobody watching: leave the session alone
    // a write that has made no progress for write_timeout: the client does not read
    const auto now = Clock::now();
    for (auto& w : clients) {
      auto c = w.lock();
      if (c && c->writing && now - c->write_started > write_timeout) drop_slow(*c);
    }

    // newest snapshot; a new scene generation goes out before the state that refers to it
    if (!session.read_snapshot(*snap)) continue;
    // (only a newer generation: a session whose scene() reports another numbering must not
    // make the server re-send the scene every tick)
    if (!scene_msg || snap->scene_generation > scene_generation) refresh_scene();
    const auto state = std::make_shared<const std::string>(encode_state(*snap));
    for_each_client([&](Client& c) { set_state(c, state); });

    // metrics at a lower rate, and at once when the run state changes (Stop shows the report)
    const bool run_changed = snap->run != last_run;
    last_run = snap->run;
    if (run_changed || n % metrics_every == 0) {
      const auto metrics =
          std::make_shared<const std::string>(encode_metrics(session.metrics(), snap->run));
      for_each_client([&](Client& c) { push_text(c, metrics); });
    }
  }
}

Server::Server(LiveSession& session, ServerOptions options)
    : impl_(std::make_unique<Impl>(session, std::move(options))) {
  if (!(impl_->opt.stream_hz >= 1.0 && impl_->opt.stream_hz <= 250.0))
    throw std::invalid_argument("web: stream_hz = " + std::to_string(impl_->opt.stream_hz) +
                                " must be in [1, 250]");
  if (!(impl_->opt.write_timeout >= 0.05 && impl_->opt.write_timeout <= 60.0))
    throw std::invalid_argument("web: write_timeout = " + std::to_string(impl_->opt.write_timeout) +
                                " s must be in [0.05, 60]");
  impl_->start();
}

Server::~Server() { impl_->shutdown(); }

std::uint16_t Server::port() const noexcept { return impl_->bound_port; }
const ServerOptions& Server::options() const noexcept { return impl_->opt; }

ServerStats Server::stats() const noexcept { return impl_->stats(); }

}  // namespace af::web
