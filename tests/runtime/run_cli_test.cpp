// `angioforce run` end to end (the real binary, AF_CLI_PATH): every safety option is checked
// with a one-line error before anything is opened, and with a device on a pseudo-terminal the
// device's declared limit binds whatever the options say.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "../common/cli_test.hpp"
#include "angioforce/device/emulator.hpp"
#include "angioforce/device/transport.hpp"

namespace af {
namespace {

namespace fs = std::filesystem;

class RunCli : public test::CliTest {
 protected:
  // runs `angioforce run <args>`; returns the exit code, stdout in out_, stderr in err_
  int run(const std::string& args) { return CliTest::run("run " + args); }
};

TEST_F(RunCli, RefusesEverySafetyOptionOutsideItsRangeWithOneLine) {
  // (a device that does not exist: reaching it would be a different error)
  const std::string base = "--device serial:/nonexistent/angioforce-port --no-ui ";
  struct Case {
    const char* args;
    const char* option;
  };
  for (const Case& c :
       {Case{"--slew nan", "--slew"}, Case{"--slew -5", "--slew"}, Case{"--slew 0", "--slew"},
        Case{"--slew inf", "--slew"}, Case{"--max-force -1", "--max-force"},
        Case{"--max-force nan", "--max-force"}, Case{"--max-force 1e9", "--max-force"},
        Case{"--max-force 0", "--max-force"}, Case{"--max-torque -1", "--max-torque"},
        Case{"--max-torque nan", "--max-torque"}, Case{"--rate nan", "--rate"},
        Case{"--rate 1e6", "--rate"}, Case{"--duration inf", "--duration"},
        Case{"--duration -1", "--duration"}, Case{"--force-threshold nan", "--force-threshold"},
        Case{"--key-speed nan", "--key-speed"}}) {
    SCOPED_TRACE(c.args);
    EXPECT_EQ(run(base + c.args), 1);
    EXPECT_EQ(err_.rfind("angioforce: error: ", 0), 0u) << err_;
    EXPECT_NE(err_.find(c.option), std::string::npos) << err_;
    EXPECT_EQ(std::count(err_.begin(), err_.end(), '\n'), 1) << err_;
  }
}

TEST_F(RunCli, RefusesEveryTimingOptionOutsideItsRangeWithOneLine) {
  const std::string base = "--device virtual --no-ui --scenario bend --duration 0.1 ";
  struct Case {
    const char* args;
    const char* message;
  };
  for (const Case& c :
       {Case{"--wait busy", "--wait 'busy': must be sleep, sleep-spin, spin or adaptive"},
        Case{"--wait ''", "--wait '': must be"}, Case{"--spin-margin-us nan", "--spin-margin-us"},
        Case{"--spin-margin-us -1", "--spin-margin-us -1"},
        Case{"--spin-margin-us 20000", "--spin-margin-us 20000"},
        Case{"--cpu 1023", "--cpu 1023: must be -1 (not pinned) or a CPU this process may use"},
        Case{"--cpu -3", "--cpu -3"}, Case{"--warmup -1", "--warmup -1"},
        Case{"--warmup nan", "--warmup nan"},
        Case{"--sleep-chunk-us 5", "--sleep-chunk-us 5: must be 0 (one sleep) or in [10, 10000]"},
        Case{"--sleep-chunk-us nan", "--sleep-chunk-us nan"}}) {
    SCOPED_TRACE(c.args);
    EXPECT_EQ(run(base + c.args), 1);
    EXPECT_EQ(err_.rfind("angioforce: error: ", 0), 0u) << err_;
    EXPECT_NE(err_.find(c.message), std::string::npos) << err_;
    EXPECT_EQ(std::count(err_.begin(), err_.end(), '\n'), 1) << err_;
  }
}

TEST_F(RunCli, APinnedAdaptiveRunReportsHowItRan) {
  const unsigned n = std::thread::hardware_concurrency();
  if (n < 2) GTEST_SKIP() << "needs two CPUs";
  // the last CPU, if this process may use it (cpusets); the run refuses others with one line
  const int cpu = static_cast<int>(n) - 1;
  const int rc =
      run("--device virtual --no-ui --no-realtime --scenario bend --set "
          "instrument.n_nodes=40 --duration 0.3 --wait adaptive --spin-margin-us 50 "
          "--cpu " +
          std::to_string(cpu));
  if (rc == 1 && err_.find("--cpu") != std::string::npos) GTEST_SKIP() << err_;
  ASSERT_EQ(rc, 0) << err_;
  const std::string all = out_ + err_;
  EXPECT_NE(all.find("haptic thread on CPU " + std::to_string(cpu)), std::string::npos) << all;
  EXPECT_NE(all.find("wait adaptive (margin 50 us at least)"), std::string::npos) << all;
  EXPECT_NE(all.find("wake-up lateness p50"), std::string::npos) << all;
}

TEST_F(RunCli, TheDevicesDeclaredLimitBindsWithTheWidestOptions) {
  std::string slave;
  auto master = open_pty_master(slave);
  EmulatorOptions eo;
  eo.trajectory = make_constant_speed(0.03, 2.0);
  eo.caps.max_force = 0.02;  // [N] far below what the engine asks for
  eo.caps.max_torque = 1e-4;
  DeviceEmulator emu(std::move(master), eo);
  int rc = -1;
  std::thread host([&] {
    rc = run("--device serial:" + slave +
             " --no-ui --no-realtime --scenario bend --set instrument.n_nodes=40 --max-force 100 "
             "--max-torque 10 --slew 1e7 --duration 3");
  });
  const bool ok = emu.run();
  host.join();
  ASSERT_TRUE(ok) << err_;
  EXPECT_EQ(rc, 0) << err_;
  ASSERT_GT(emu.force_log().size(), 1000u);
  bool clamped = false;
  double largest = 0.0;
  for (const auto& e : emu.force_log()) {
    ASSERT_TRUE(std::isfinite(e.force) && std::isfinite(e.torque));
    ASSERT_LE(std::abs(e.force), 0.02);
    ASSERT_LE(std::abs(e.torque), 1e-4);
    clamped |= (e.flags & proto::kForceClamped) != 0;
    largest = std::max(largest, std::abs(e.force));
  }
  EXPECT_TRUE(clamped);
  EXPECT_EQ(largest, 0.02);
}

}  // namespace
}  // namespace af
