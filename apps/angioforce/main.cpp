// angioforce: the command-line front end. Each subcommand lives in its own cmd_*.cpp.
#include <cstdio>
#include <exception>

#include "commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"angioforce: force feedback for virtual vascular interventional surgery"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "angioforce 0.1.0");
#ifdef AF_HAVE_CMD_SIMULATE
  af::cli::register_simulate(app);
#endif
#ifdef AF_HAVE_CMD_INSPECT
  af::cli::register_inspect(app);
#endif
#ifdef AF_HAVE_CMD_REFERENCE
  af::cli::register_reference(app);
#endif
#ifdef AF_HAVE_CMD_CALIBRATE
  af::cli::register_calibrate(app);
#endif
#ifdef AF_HAVE_CMD_RUN
  af::cli::register_run(app);
#endif
#ifdef AF_HAVE_CMD_EMULATE_DEVICE
  af::cli::register_emulate_device(app);
#endif
#ifdef AF_HAVE_CMD_REPLAY
  af::cli::register_replay(app);
#endif
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "angioforce: error: %s\n", e.what());
    return 1;
  }
  return af::cli::exit_code();
}
