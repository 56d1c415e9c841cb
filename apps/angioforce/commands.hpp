#pragma once
// Each subcommand of the angioforce CLI registers itself on the app. A registration adds a
// CLI11 subcommand and its callback; the callback throws on error (main prints a one-line
// message naming the problem and exits 1) or returns normally.
#include <CLI/CLI.hpp>

namespace af::cli {

void register_simulate(CLI::App& app);        // also `scenarios`
void register_inspect(CLI::App& app);
void register_reference(CLI::App& app);
void register_calibrate(CLI::App& app);
void register_run(CLI::App& app);
void register_emulate_device(CLI::App& app);
void register_replay(CLI::App& app);

/// Exit code a command asks main to return (0 unless set).
int& exit_code();

}  // namespace af::cli
