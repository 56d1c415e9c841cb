// The C ABI's haptic sessions: af::HapticSession behind a handle, plus the host-driven device
// (device/host_link.hpp). include/angioforce/angioforce.h.
#include <cmath>
#include <cstring>
#include <string>

#include "angioforce/angioforce.h"
#include "angioforce/device/host_link.hpp"
#include "angioforce/device/transport.hpp"
#include "angioforce/io/scenario.hpp"
#include "angioforce/runtime/session.hpp"
#include "capi_internal.hpp"

namespace af::capi {
void fill_report_public(const StepReport& r, af_report& o) noexcept;

namespace {

struct SessionObj {
  std::shared_ptr<HostLink> host;  // for device "host"; outlives the session
  std::unique_ptr<HapticSession> session;
  ~SessionObj() { session.reset(); }  // stop and join before the host link goes
};

HandleTable<SessionObj>& sessions() {
  static auto* t = new HandleTable<SessionObj>();  // never destroyed (see capi_sim.cpp)
  return *t;
}

std::uintptr_t key(af_session h) noexcept { return reinterpret_cast<std::uintptr_t>(h); }

#define AF_SESSION(var, handle)                                                           \
  std::shared_ptr<SessionObj> var##_ptr = sessions().get(key(handle));                    \
  if (!var##_ptr)                                                                         \
    return fail(AF_ERR_HANDLE,                                                            \
                std::string(fn) + ": " +                                                  \
                    (handle ? "invalid or destroyed af_session" : "af_session is NULL")); \
  SessionObj& var = *var##_ptr

bool positive_finite(double v) noexcept { return std::isfinite(v) && v > 0; }

}  // namespace
}  // namespace af::capi

using namespace af;
using namespace af::capi;

extern "C" {

int af_session_options_init(af_session_options* options, size_t size) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_CHECK_PTR(options);
    if (size != sizeof(af_session_options))
      return fail(AF_ERR_SIZE, std::string(fn) + ": size " + std::to_string(size) +
                                   " is not sizeof(af_session_options) = " +
                                   std::to_string(sizeof(af_session_options)));
    const SessionOptions d;
    std::memset(options, 0, sizeof *options);
    options->struct_size = sizeof *options;
    options->scenario = "aortic-arch";
    options->device = "virtual";
    options->rate = d.rate;
    options->duration = 0.0;
    options->max_force = d.safety.max_force;
    options->max_torque = d.safety.max_torque;
    options->force_slew = d.safety.force_slew;
    options->torque_slew = d.safety.torque_slew;
    options->watchdog = d.watchdog;
    options->feedback = AF_FEEDBACK_FUSED;
    options->realtime = 0;
    options->play_trajectory = 0;
    return AF_OK;
  });
}

int af_session_create(const af_session_options* o, af_session* out) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_CHECK_PTR(out);
    *out = nullptr;
    AF_CHECK_PTR(o);
    if (o->struct_size != sizeof(af_session_options))
      return fail(
          AF_ERR_SIZE,
          std::string(fn) + ": options->struct_size " + std::to_string(o->struct_size) +
              " is not sizeof(af_session_options) = " + std::to_string(sizeof(af_session_options)) +
              " (call af_session_options_init)");
    if (o->n_overrides > 0) AF_CHECK_PTR(o->overrides);
    auto arg = [&](const char* name, double v) {
      return fail(AF_ERR_ARGUMENT, std::string(fn) + ": options->" + name + " = " +
                                       std::to_string(v) + " must be finite and > 0");
    };
    if (!positive_finite(o->max_force)) return arg("max_force", o->max_force);
    if (!positive_finite(o->max_torque)) return arg("max_torque", o->max_torque);
    if (!positive_finite(o->force_slew)) return arg("force_slew", o->force_slew);
    if (!positive_finite(o->torque_slew)) return arg("torque_slew", o->torque_slew);
    if (!positive_finite(o->watchdog)) return arg("watchdog", o->watchdog);
    if (o->feedback != AF_FEEDBACK_FUSED && o->feedback != AF_FEEDBACK_PROXIMAL)
      return fail(AF_ERR_ARGUMENT, std::string(fn) + ": options->feedback = " +
                                       std::to_string(o->feedback) + " is not an AF_FEEDBACK_*");

    SessionOptions so;
    so.scenario = o->scenario ? o->scenario : "aortic-arch";
    for (std::size_t i = 0; i < o->n_overrides; ++i) {
      if (!o->overrides[i])
        return fail(AF_ERR_NULL,
                    std::string(fn) + ": options->overrides[" + std::to_string(i) + "] is NULL");
      so.overrides.emplace_back(o->overrides[i]);
    }
    so.device = o->device ? o->device : "virtual";
    so.rate = o->rate;
    so.duration = o->duration;
    so.safety.max_force = o->max_force;
    so.safety.max_torque = o->max_torque;
    so.safety.force_slew = o->force_slew;
    so.safety.torque_slew = o->torque_slew;
    so.watchdog = o->watchdog;
    so.feedback =
        o->feedback == AF_FEEDBACK_PROXIMAL ? FeedbackForce::kProximal : FeedbackForce::kFused;
    so.realtime = o->realtime != 0;
    if (o->record_path) so.record_path = o->record_path;
    if (o->weights_path) {
      so.weights = load_weights_json(o->weights_path);
      so.weights_source = o->weights_path;
    }
    auto obj = std::make_shared<SessionObj>();
    if (so.device == "host") {
      HostDeviceConfig hc;
      hc.max_force = o->max_force;
      hc.max_torque = o->max_torque;
      obj->host = std::make_shared<HostLink>(hc);
      HostLink* link = obj->host.get();
      so.open_transport = [link] { return link->open_transport(); };
    } else if (so.device != "virtual" && so.device.rfind("serial:", 0) != 0 &&
               so.device.rfind("udp:", 0) != 0) {
      return fail(AF_ERR_ARGUMENT, std::string(fn) + ": options->device '" + so.device +
                                       "' is not virtual, host, serial:<path>[@baud] or "
                                       "udp:<host>:<port>");
    }
    if (o->play_trajectory) {
      if (so.device != "virtual")
        return fail(AF_ERR_ARGUMENT,
                    std::string(fn) + ": play_trajectory needs the virtual device");
      const Scenario sc = load_scenario(so.scenario, so.overrides);
      if (!sc.trajectory)
        return fail(AF_ERR_INPUT,
                    std::string(fn) + ": scenario '" + sc.name + "' has no trajectory to play");
      so.trajectory = sc.trajectory;
    }
    try {
      obj->session = std::make_unique<HapticSession>(std::move(so));
    } catch (const InputError&) {
      throw;
    } catch (const std::invalid_argument& e) {
      return fail(AF_ERR_ARGUMENT, e.what());
    } catch (const std::runtime_error& e) {
      return fail(AF_ERR_DEVICE, e.what());  // opening the device (serial, udp)
    }
    const std::uintptr_t h = sessions().add(std::move(obj));
    if (h == 0) return fail(AF_ERR_INTERNAL, std::string(fn) + ": too many sessions");
    *out = reinterpret_cast<af_session>(h);
    return AF_OK;
  });
}

int af_session_start(af_session session) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SESSION(s, session);
    try {
      s.session->start();
    } catch (const std::logic_error&) {
      return fail(AF_ERR_STATE, std::string(fn) + ": the session was already started");
    }
    return AF_OK;
  });
}

int af_session_stop(af_session session) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SESSION(s, session);
    s.session->stop();
    return AF_OK;
  });
}

int af_session_wait(af_session session, double timeout, int32_t* stopped) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SESSION(s, session);
    if (std::isnan(timeout)) return fail(AF_ERR_ARGUMENT, std::string(fn) + ": timeout is NaN");
    bool done = true;
    if (timeout < 0)
      s.session->wait();
    else
      done = s.session->wait_for(timeout);
    if (stopped) *stopped = done ? 1 : 0;
    return AF_OK;
  });
}

int af_session_destroy(af_session session) {
  if (!session) return AF_OK;
  return guard(__func__, [&](const char* fn) -> int {
    std::shared_ptr<SessionObj> p = sessions().remove(key(session));
    if (!p) return fail(AF_ERR_HANDLE, std::string(fn) + ": invalid or destroyed af_session");
    p->session->stop();
    p.reset();  // joins here unless a call in flight still holds it
    return AF_OK;
  });
}

int af_session_pause(af_session session, int32_t paused) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SESSION(s, session);
    UiCommand c{paused ? UiCommand::Type::kPause : UiCommand::Type::kStart};
    if (!s.session->post(c))
      return fail(AF_ERR_STATE, std::string(fn) + ": the command queue is full; try again");
    return AF_OK;
  });
}

int af_session_keys(af_session session, int32_t push, int32_t pull, int32_t rotate_ccw,
                    int32_t rotate_cw) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SESSION(s, session);
    UiCommand c{UiCommand::Type::kKeys};
    c.push = push != 0;
    c.pull = pull != 0;
    c.rotate_ccw = rotate_ccw != 0;
    c.rotate_cw = rotate_cw != 0;
    if (!s.session->post(c))
      return fail(AF_ERR_STATE, std::string(fn) + ": the command queue is full; try again");
    return AF_OK;
  });
}

int af_session_snapshot(af_session session, af_snapshot* out, size_t out_size) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SESSION(s, session);
    AF_CHECK_PTR(out);
    if (out_size != sizeof(af_snapshot))
      return fail(AF_ERR_SIZE,
                  std::string(fn) + ": out_size " + std::to_string(out_size) +
                      " is not sizeof(af_snapshot) = " + std::to_string(sizeof(af_snapshot)));
    thread_local Snapshot snap;  // 16 kB: not on the caller's stack
    if (!s.session->read_snapshot(snap))
      return fail(AF_ERR_STATE, std::string(fn) + ": no snapshot yet (session not started)");
    af_snapshot& o = *out;
    std::memset(&o, 0, sizeof o);
    o.tick = snap.tick;
    o.t = snap.t;
    fill_report_public(snap.report, o.report);
    o.insertion_speed = snap.insertion_speed;
    o.force_command = snap.force_command;
    o.torque_command = snap.torque_command;
    for (int i = 0; i < AF_NUM_COMPONENTS; ++i)
      o.weights[i] = snap.weights[static_cast<std::size_t>(i)];
    o.tip_branch = snap.tip_branch_index;
    o.tip_arc_length = snap.tip_arc_length;
    o.link = static_cast<int32_t>(snap.link);
    o.run = static_cast<int32_t>(snap.run);
    o.force_warning = snap.force_warning ? 1 : 0;
    o.n_nodes = snap.n_nodes;
    o.frames_dropped = snap.frames_dropped;
    o.overruns = snap.telemetry.overruns;
    o.period_p99 = snap.telemetry.period_p99;
    o.compute_p99 = snap.telemetry.compute_p99;
    return AF_OK;
  });
}

int af_session_nodes(af_session session, double* xyz, size_t capacity, int32_t* n_nodes) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SESSION(s, session);
    AF_CHECK_PTR(n_nodes);
    thread_local Snapshot snap;
    *n_nodes = 0;
    if (!s.session->read_snapshot(snap))
      return fail(AF_ERR_STATE, std::string(fn) + ": no snapshot yet (session not started)");
    const auto n = static_cast<std::size_t>(snap.n_nodes);
    *n_nodes = snap.n_nodes;
    if (!xyz && capacity == 0) return AF_OK;
    AF_CHECK_PTR(xyz);
    if (capacity < 3 * n)
      return fail(AF_ERR_SIZE, std::string(fn) + ": xyz (doubles) holds " +
                                   std::to_string(capacity) + ", needs " + std::to_string(3 * n));
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t k = 0; k < 3; ++k) xyz[3 * i + k] = snap.x[i][k];
    return AF_OK;
  });
}

int af_session_host_write(af_session session, double insertion, double rotation) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SESSION(s, session);
    if (!s.host)
      return fail(AF_ERR_STATE, std::string(fn) + ": the session's device is not \"host\"");
    if (!std::isfinite(insertion) || !std::isfinite(rotation))
      return fail(AF_ERR_ARGUMENT, std::string(fn) + ": insertion and rotation must be finite");
    s.host->write_motion(insertion, rotation);
    return AF_OK;
  });
}

int af_session_host_read(af_session session, af_host_force* out, size_t out_size) {
  return guard(__func__, [&](const char* fn) -> int {
    AF_SESSION(s, session);
    AF_CHECK_PTR(out);
    if (out_size != sizeof(af_host_force))
      return fail(AF_ERR_SIZE,
                  std::string(fn) + ": out_size " + std::to_string(out_size) +
                      " is not sizeof(af_host_force) = " + std::to_string(sizeof(af_host_force)));
    if (!s.host)
      return fail(AF_ERR_STATE, std::string(fn) + ": the session's device is not \"host\"");
    const HostForce f = s.host->read_force();
    out->force = f.force;
    out->torque = f.torque;
    out->flags = f.flags;
    out->connected = static_cast<int32_t>(f.connected);
    out->commands = f.commands;
    return AF_OK;
  });
}

}  // extern "C"
