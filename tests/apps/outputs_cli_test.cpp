// Output files and damaged inputs end to end (docs/output-files.md, docs/runtime.md): `--out`
// never replaces a link or FIFO, calibrate writes all of its outputs or none, replay reports a
// damaged recording as an error with its place. Runs the real binary (AF_CLI_PATH). Nothing
// here writes to /dev: special files are made in a temporary directory.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "../common/cli_test.hpp"
#include "angioforce/io/trace.hpp"
#include "angioforce/runtime/recording.hpp"

namespace af {
namespace {

namespace fs = std::filesystem;

using test::read_file;

bool is_fifo(const std::string& p) {
  struct stat st;
  return ::lstat(p.c_str(), &st) == 0 && S_ISFIFO(st.st_mode);
}

class OutputsCli : public test::CliTest {
 protected:
  // a short bend push with wall contact (0.5 s, 40 nodes)
  static std::string bend_args() {
    return "simulate --scenario bend --speed 0.1 --duration 0.5 --nodes 40";
  }
};

TEST_F(OutputsCli, SimulateOutThroughASymlinkKeepsTheLink) {
  write("real.csv", "old\n");
  fs::create_symlink("real.csv", file("latest.csv"));
  ASSERT_EQ(run("simulate --scenario straight --duration 0.05 --nodes 12 --out '" +
                file("latest.csv") + "'"),
            0)
      << err_;
  EXPECT_TRUE(fs::is_symlink(file("latest.csv")));
  EXPECT_EQ(fs::read_symlink(file("latest.csv")), fs::path("real.csv"));
  EXPECT_NEAR(static_cast<double>(read_trace_csv(file("real.csv")).size()), 50.0, 1.0);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 4)
      << "only real.csv, latest.csv, stdout, stderr";
}

TEST_F(OutputsCli, SimulateOutToAFifoWritesThroughIt) {
  const std::string fifo = file("pipe");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // a reader like `cat pipe > got.csv`, waiting in open() before the command starts
  std::string got;
  std::thread reader([&] {
    const int fd = ::open(fifo.c_str(), O_RDONLY);
    if (fd < 0) return;
    char buf[4096];
    for (ssize_t n; (n = ::read(fd, buf, sizeof buf)) > 0;)
      got.append(buf, static_cast<std::size_t>(n));
    ::close(fd);
  });
  const int rc =
      run("simulate --scenario straight --duration 0.05 --nodes 12 --out '" + fifo + "'");
  if (rc != 0) {
    // unblock the reader
    const int fd = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
    if (fd >= 0) ::close(fd);
  }
  reader.join();
  ASSERT_EQ(rc, 0) << err_;
  EXPECT_TRUE(is_fifo(fifo));
  EXPECT_EQ(got.substr(0, got.find('\n')), trace_header());
  EXPECT_EQ(std::count(got.begin(), got.end(), '\n'), 51);
}

TEST_F(OutputsCli, SimulateOutToAFifoNobodyReadsIsRefusedAndKept) {
  const std::string fifo = file("pipe");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  expect_one_line_error(
      run("simulate --scenario straight --duration 0.05 --nodes 12 --out '" + fifo + "'"),
      fifo + ": cannot write: it is a FIFO and nobody reads it");
  EXPECT_TRUE(is_fifo(fifo));
}

TEST_F(OutputsCli, SimulateOutOnADirectoryFailsBeforeTheRun) {
  fs::create_directories(dir_ / "adir");
  expect_one_line_error(
      run("simulate --scenario straight --duration 0.05 --out '" + file("adir") + "'"),
      file("adir") + ": cannot write: it is a directory");
  EXPECT_EQ(out_, "");  // not even the weights line: the run did not start
  EXPECT_TRUE(fs::is_directory(dir_ / "adir"));
}

TEST_F(OutputsCli, SimulateAbsurdValuesAreRangeErrors) {
  const std::string out = "--out '" + file("t.csv") + "'";
  expect_one_line_error(run("simulate --scenario bend --speed 1e300 --duration 1 " + out),
                        "bend.json: trajectory.speed_m_s = 1e+300 must be in [-1, 1]");
  expect_one_line_error(run("simulate --scenario bend --duration 1e300 " + out),
                        "trajectory.duration_s = 1e+300 must be in (0, 3600]");
  expect_one_line_error(run("simulate --scenario bend --dt 1e-9 " + out),
                        "sim.dt_s = 1e-09 must be in [0.000001, 0.01]");
  expect_one_line_error(run("simulate --scenario bend --set instrument.length_m=1e300 " + out),
                        "instrument.length_m = 1e+300 must be in (0, 10]");
  write("deep.csv", "t,insertion,rotation\n0,0,0\n1,1e308,0\n");
  expect_one_line_error(
      run("simulate --scenario bend --trajectory '" + file("deep.csv") + "' " + out),
      file("deep.csv") + ":3: insertion = 1e+308 m must be in [-10, 10]");
  // in range key by key, too many steps together: refused before allocating
  expect_one_line_error(
      run("simulate --scenario bend --dt 1e-6 --duration 3600 --speed 1e-5 " + out),
      "is 3.6e+09 steps, more than the limit of 5000000 steps");
  EXPECT_FALSE(fs::exists(file("t.csv")));
}

TEST_F(OutputsCli, CalibrateReportOnARegularFileWritesNothing) {
  write("ref.csv", "t,f_collision,f_friction\n0,0,0\n0.1,0.1,0.01\n");
  write("report", "a plain file\n");
  expect_one_line_error(
      run("calibrate --scenario bend --train '" + file("ref.csv") + "' --out '" +
          file("w/weights.json") + "' --report '" + file("report") + "'"),
      file("report") + ": cannot write: " + file("report") + " is a regular file");
  EXPECT_FALSE(fs::exists(file("w")));
  EXPECT_EQ(read_file(file("report")), "a plain file\n");
}

TEST_F(OutputsCli, CalibrateWritesWeightsAndReportAllOrNothing) {
  // the reference: our own bend trace with its components scaled (a fused error that is not 0)
  const std::string ref = file("ref.csv");
  ASSERT_EQ(run(bend_args() + " --out '" + ref + "'"), 0) << err_;
  std::vector<StepReport> rows = read_trace_csv(ref);
  for (StepReport& r : rows) {
    r.f_collision *= 0.9;
    r.f_friction *= 1.2;
    r.f_blood = r.f_viscous = r.f_sum = std::nan("");  // as a reference without them
  }
  write_trace_csv(ref, rows);
  const std::string calib = "calibrate --scenario bend --set instrument.n_nodes=40 --train '" +
                            ref + "' --out '" + file("weights.json") + "' --report '" +
                            file("rep") + "'";
  // a report file that cannot be replaced (a directory where index.html goes): nothing written,
  // not even weights.json, which comes first
  fs::create_directories(dir_ / "rep" / "index.html");
  EXPECT_EQ(run(calib), 1) << err_;
  EXPECT_NE(err_.find("angioforce: error: " + file("rep/index.html") +
                      ": cannot write: it is a directory\n"),
            std::string::npos)
      << err_;
  EXPECT_FALSE(fs::exists(file("weights.json")));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_ / "rep"), fs::directory_iterator()), 1);
  // with the way clear, both
  fs::remove(dir_ / "rep" / "index.html");
  ASSERT_EQ(run(calib), 0) << err_;
  const auto w = nlohmann::json::parse(read_file(file("weights.json")));
  EXPECT_EQ(w["format"], "angioforce-weights");
  EXPECT_NE(read_file(file("rep/index.html")).find("<html"), std::string::npos);
}

// a recording of 1 s of `run` with the virtual device playing the scenario's push
class ReplayCli : public OutputsCli {
 protected:
  std::string record() {
    const std::string rec = file("session.afrec");
    EXPECT_EQ(run("run --scenario straight --set trajectory.duration_s=1 --no-ui --no-realtime "
                  "--record '" +
                  rec + "'"),
              0)
        << err_;
    return rec;
  }
  // rewrites `rec` into `out` with the header or first scene JSON edited
  static void rewrite(const std::string& rec, const std::string& out,
                      const std::function<void(nlohmann::json&)>& header,
                      const std::function<void(nlohmann::json&)>& scene) {
    const Recording r = read_recording(rec);
    RecordWriter w(out);
    nlohmann::json h = nlohmann::json::parse(r.header_json);
    if (header) header(h);
    const std::string hs = h.dump();
    w.add(RecordType::kHeader, hs.data(), hs.size());
    for (std::size_t i = 0; i < r.scenes.size(); ++i) {
      nlohmann::json s = nlohmann::json::parse(r.scenes[i].json);
      if (scene && i == 0) scene(s);
      const std::string ss = s.dump();
      w.add(RecordType::kScene, ss.data(), ss.size());
      if (i == 0)
        for (const TickRecord& t : r.ticks) w.add_tick(t);
    }
    w.add(RecordType::kEnd, nullptr, 0);
    w.flush();
  }
};

TEST_F(ReplayCli, DamagedRecordingIsAnErrorThatSaysWhere) {
  const std::string rec = record();
  ASSERT_EQ(run("replay '" + rec + "'"), 0) << err_;
  EXPECT_NE(out_.find("forces reproduced bit for bit"), std::string::npos) << out_;

  // one byte flipped in the middle of the file
  std::string bytes = read_file(rec);
  ASSERT_GT(bytes.size(), 10000u);
  const std::size_t at = bytes.size() / 2;
  bytes[at] = static_cast<char>(bytes[at] ^ 0x5a);
  write("damaged.afrec", bytes);
  expect_one_line_error(run("replay '" + file("damaged.afrec") + "'"), "damaged record");
  EXPECT_NE(err_.find(file("damaged.afrec") + ": record "), std::string::npos) << err_;
  EXPECT_NE(err_.find(" at byte "), std::string::npos) << err_;
  EXPECT_EQ(out_.find("bit for bit"), std::string::npos) << out_;

  // a record's length field overwritten: not mistaken for a cut-off end
  bytes = read_file(rec);
  const std::uint32_t huge = 1u << 30;
  std::memcpy(bytes.data() + 8, &huge, 4);  // the header's length
  write("length.afrec", bytes);
  expect_one_line_error(run("replay '" + file("length.afrec") + "'"),
                        ": record 0 at byte 8: damaged record");
}

TEST_F(ReplayCli, CutOffEndIsReplayedUpToTheLastCompleteTick) {
  const std::string rec = record();
  const auto size = fs::file_size(rec);
  fs::resize_file(rec, size - 37);  // inside the last records, as a kill -9 leaves it
  ASSERT_EQ(run("replay '" + rec + "'"), 0) << err_;
  const std::string log = out_ + err_;
  EXPECT_NE(log.find("the session was cut short"), std::string::npos) << log;
  EXPECT_NE(log.find("incomplete record"), std::string::npos) << log;
  EXPECT_NE(log.find("forces reproduced bit for bit"), std::string::npos) << log;
}

TEST_F(ReplayCli, WrongTypesInTheJsonNameFileRecordAndKey) {
  const std::string rec = record();
  const std::string bad = file("bad.afrec");
  rewrite(
      rec, bad, [](nlohmann::json& h) { h["rate"] = "fast"; }, nullptr);
  expect_one_line_error(run("replay '" + bad + "'"),
                        bad + ": record 0 (header): rate = \"fast\" must be a number");
  rewrite(
      rec, bad, [](nlohmann::json& h) { h["safety"]["max_force"] = true; }, nullptr);
  expect_one_line_error(run("replay '" + bad + "'"),
                        bad + ": record 0 (header): safety.max_force = true must be a number");
  rewrite(rec, bad, nullptr, [](nlohmann::json& s) { s["scenario"] = 5; });
  expect_one_line_error(run("replay '" + bad + "'"), bad + ": record 1 (scene of generation ");
  EXPECT_EQ(err_.find("json.exception"), std::string::npos) << err_;
  rewrite(rec, bad, nullptr, [](nlohmann::json& s) { s["generation"] = "zero"; });
  expect_one_line_error(run("replay '" + bad + "'"), bad + ": record 1 at byte ");
}

TEST_F(ReplayCli, OutIsCheckedBeforeTheReplay) {
  const std::string rec = record();
  fs::create_directories(dir_ / "adir");
  expect_one_line_error(run("replay '" + rec + "' --out '" + file("adir") + "'"),
                        file("adir") + ": cannot write: it is a directory");
  EXPECT_EQ(out_.find("replayed"), std::string::npos) << out_;
}

}  // namespace
}  // namespace af
