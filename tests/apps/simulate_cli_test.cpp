// `angioforce scenarios` and `angioforce simulate` end to end: exit codes, one-line errors, no
// output left behind on error, determinism. Runs the real binary (AF_CLI_PATH).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "../common/cli_test.hpp"
#include "angioforce/io/trace.hpp"

namespace af {
namespace {

namespace fs = std::filesystem;

using test::read_file;

class Cli : public test::CliTest {
 protected:
  // a bad input: exit code 1, exactly one line on stderr naming the problem, nothing written
  void expect_error(const std::string& args, const std::string& fragment) {
    const std::string trace = file("trace.csv");
    SCOPED_TRACE(args);
    expect_one_line_error(run(args + " --out '" + trace + "'"), fragment);
    EXPECT_FALSE(fs::exists(trace));
    EXPECT_FALSE(fs::exists(trace + ".tmp"));
  }
};

TEST_F(Cli, ScenariosListsEveryBuiltinOnOneLineEach) {
  ASSERT_EQ(run("scenarios"), 0) << err_;
  const char* names[] = {"aortic-arch",
                         "arch-descending-aorta",
                         "arch-left-common-carotid",
                         "arch-left-subclavian",
                         "bend",
                         "stenosis",
                         "straight",
                         "straight-flow"};
  std::size_t pos = 0;
  for (const char* name : names) {
    const std::size_t nl = out_.find('\n', pos);
    ASSERT_NE(nl, std::string::npos) << out_;
    const std::string line = out_.substr(pos, nl - pos);
    EXPECT_EQ(line.rfind(std::string(name) + " ", 0), 0u) << line;
    EXPECT_GT(line.size(), 30u) << "no description: " << line;
    pos = nl + 1;
  }
  EXPECT_EQ(pos, out_.size()) << out_;
}

TEST_F(Cli, SimulateWritesTheTraceAndPrintsWeightsAndSummary) {
  const std::string trace = file("straight.csv");
  ASSERT_EQ(run("simulate --scenario straight --speed 0.01 --duration 0.05 --nodes 20 --out '" +
                trace + "'"),
            0)
      << err_;
  // not a terminal: no progress bar, nothing on stderr
  EXPECT_EQ(err_, "");
  EXPECT_NE(out_.find("fusion weights: collision 0.856, friction 0.144"), std::string::npos)
      << out_;
  EXPECT_NE(out_.find("f_proximal"), std::string::npos) << out_;
  EXPECT_NE(out_.find("contact"), std::string::npos) << out_;
  const std::string text = read_file(trace);
  EXPECT_EQ(text.substr(0, text.find('\n')), trace_header());
  const auto rows = read_trace_csv(trace);
  // 0.05 s at the default dt = 1 ms
  EXPECT_NEAR(static_cast<double>(rows.size()), 50.0, 1.0);
  EXPECT_NEAR(rows.back().insertion, 0.0005, 1e-6);
  EXPECT_FALSE(fs::exists(trace + ".tmp"));
}

TEST_F(Cli, DtAndSetOverridesReachTheRun) {
  const std::string trace = file("dt.csv");
  ASSERT_EQ(run("simulate --scenario straight --speed 0.01 --duration 0.05 --dt 0.002 "
                "--set instrument.n_nodes=12 --set forces.friction.mu=0.25 --out '" +
                trace + "'"),
            0)
      << err_;
  EXPECT_NEAR(static_cast<double>(read_trace_csv(trace).size()), 25.0, 1.0);
  EXPECT_NE(out_.find("12 nodes"), std::string::npos) << out_;
}

TEST_F(Cli, TwoRunsGiveIdenticalTraces) {
  // pushed fast into the bend so that the run includes wall contact
  const std::string args = "simulate --scenario bend --speed 0.1 --duration 0.5 --nodes 40 --out ";
  ASSERT_EQ(run(args + "'" + file("a.csv") + "'"), 0) << err_;
  ASSERT_EQ(run(args + "'" + file("b.csv") + "'"), 0) << err_;
  const std::string a = read_file(file("a.csv"));
  EXPECT_GT(a.size(), 1000u);
  EXPECT_EQ(a, read_file(file("b.csv")));
}

TEST_F(Cli, MissingScenarioFile) {
  expect_error("simulate --scenario /nonexistent/s.json",
               "/nonexistent/s.json: cannot open: No such file or directory");
}

TEST_F(Cli, UnknownBuiltinScenario) {
  expect_error("simulate --scenario bendd", "unknown scenario 'bendd'");
}

TEST_F(Cli, MalformedJsonNamesLineAndColumn) {
  const std::string s = write("bad.json",
                              "{\n  \"vessel\": {\"type\": \"straight\"},\n"
                              "  \"sim\": {\"dt_s\": 0.001,}\n}\n");
  expect_error("simulate --scenario '" + s + "'", s + ":3:25: syntax error");
}

TEST_F(Cli, UnknownKeyNamesTheDottedPath) {
  expect_error("simulate --scenario bend --set forces.friction.muu=0.3",
               "bend.json: unknown key forces.friction.muu");
  const std::string s = write("typo.json", R"({"vessel": {"type": "straight", "radius_mm": 4}})");
  expect_error("simulate --scenario '" + s + "' --speed 0.01 --duration 1",
               "unknown key vessel.radius_mm");
}

TEST_F(Cli, NegativeRadius) {
  expect_error("simulate --scenario bend --set instrument.radius_m=-0.001",
               "bend.json: instrument.radius_m = -0.001 must be > 0");
  const std::string s =
      write("neg.json", R"({"vessel": {"type": "straight", "radius_m": -0.004}})");
  expect_error("simulate --scenario '" + s + "' --speed 0.01 --duration 1",
               "vessel.radius_m = -0.004 must be > 0");
}

TEST_F(Cli, NonFiniteValues) {
  expect_error("simulate --scenario bend --set forces.friction.mu=NaN",
               "bend.json: forces.friction.mu = \"NaN\" is not a finite number");
  expect_error("simulate --scenario bend --speed inf --duration 1",
               "trajectory.speed_m_s = \"inf\" is not a finite number");
  const std::string s =
      write("huge.json", "{\"vessel\": {\"type\": \"straight\", \"radius_m\": 1e999}}");
  expect_error("simulate --scenario '" + s + "'", s + ":1:45: number 1e999 is out of range");
}

TEST_F(Cli, TrajectoryNotMonotoneInTime) {
  const std::string t = write("t.csv", "t,insertion,rotation\n0,0,0\n0.6,0.001,0\n0.5,0.002,0\n");
  expect_error("simulate --scenario straight --trajectory '" + t + "'",
               t + ":4: t = 0.5 s is not after the previous 0.6 s");
}

TEST_F(Cli, MissingTrajectoryFileAndConflictingFlags) {
  expect_error("simulate --scenario straight --trajectory /nonexistent/t.csv",
               "/nonexistent/t.csv: cannot open");
  const std::string t = write("t.csv", "t,insertion,rotation\n0,0,0\n1,0.01,0\n");
  expect_error("simulate --scenario straight --trajectory '" + t + "' --speed 1",
               "give --trajectory or --speed/--duration, not both");
}

TEST_F(Cli, OutputDirectoryMissing) {
  EXPECT_EQ(
      run("simulate --scenario straight --duration 0.01 --out '" + file("no/dir/t.csv") + "'"), 1);
  EXPECT_NE(err_.find("does not exist"), std::string::npos) << err_;
  EXPECT_FALSE(fs::exists(file("no")));
}

TEST_F(Cli, WeightsFileIsUsedAndNamed) {
  const std::string w =
      write("weights.json", R"({"weights": {"collision": 0.75, "friction": 0.25}, "used": )"
                            R"({"collision": true, "friction": true}, "sigma2_min_N2": 1e-6})");
  ASSERT_EQ(run("simulate --scenario straight --duration 0.01 --weights '" + w + "' --out '" +
                file("w.csv") + "'"),
            0)
      << err_;
  EXPECT_NE(
      out_.find("fusion weights: collision 0.75, friction 0.25; sigma2_min 1e-06 N^2  (from " + w +
                ")"),
      std::string::npos)
      << out_;
  const std::string bad = write("bad-weights.json", R"({"weights": {"collision": 0.5}})");
  expect_error("simulate --scenario straight --duration 0.01 --weights '" + bad + "'",
               bad + ": fusion: used weights sum to 0.5");
}

}  // namespace
}  // namespace af
