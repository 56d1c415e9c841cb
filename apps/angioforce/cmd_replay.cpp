// `angioforce replay`: re-run a recording through the engine and check the forces bit for bit.
#include <spdlog/spdlog.h>

#include <stdexcept>

#include "angioforce/io/trace.hpp"
#include "angioforce/output/output_file.hpp"
#include "angioforce/runtime/recording.hpp"
#include "commands.hpp"

namespace af::cli {

void register_replay(CLI::App& app) {
  struct Args {
    std::string in, out;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "replay", "re-run a session recording (.afrec) and compare the forces bit for bit");
  cmd->add_option("recording", a->in, "session.afrec from `angioforce run --record`")->required();
  cmd->add_option("--out", a->out, "write the recomputed trace CSV here");
  cmd->callback([a] {
    if (!a->out.empty()) (void)plan_output(a->out);  // before the replay, not after it
    const ReplayResult r = replay_recording(a->in);
    if (r.truncated)
      spdlog::warn("{} (the session was cut short; replayed up to the last complete tick)",
                   r.problem);
    else if (!r.complete)
      spdlog::warn("{}: no end record (the session did not finish cleanly)", a->in);
    if (!a->out.empty()) write_trace_csv(a->out, r.reports);
    spdlog::info("replayed {} ticks, {} engine steps", r.ticks, r.steps);
    if (r.metrics_json) spdlog::info("recorded metrics: {}", *r.metrics_json);
    if (r.mismatches == 0) {
      spdlog::info("forces reproduced bit for bit");
    } else {
      spdlog::error(
          "{} ticks differ from the recording (first at tick {}, largest difference "
          "{:.3g} N)",
          r.mismatches, r.first_mismatch_tick, r.max_abs_difference);
      exit_code() = 2;
    }
  });
}

}  // namespace af::cli
