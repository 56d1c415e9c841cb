#include "angioforce/io/trace.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "angioforce/io/scenario.hpp"
#include "io_test_util.hpp"

namespace af {
namespace {

using test::error_of;
using test::TempDir;
using test::write_file;

std::vector<StepReport> awkward_reports() {
  // values whose shortest decimal form is long, tiny, huge, negative zero and subnormal
  std::vector<StepReport> reports;
  const double values[] = {0.1,      1.0 / 3.0, kPi,     -0.0, 1e-300,
                           4.9e-324, 1.7e308,   -2.5e-7, 1e22, 0.3 - 0.1};
  for (int i = 0; i < 10; ++i) {
    StepReport r;
    r.t = 0.001 * (i + 1) + 1e-17 * i;
    r.insertion = values[i];
    r.rotation = -values[(i + 1) % 10];
    r.p_tip = Vec3(values[(i + 2) % 10], values[(i + 3) % 10], values[(i + 4) % 10]);
    r.f_collision = values[(i + 5) % 10];
    r.f_friction = std::nextafter(values[(i + 6) % 10], 1.0);
    r.f_blood = values[(i + 7) % 10];
    r.f_viscous = values[(i + 8) % 10];
    r.f_sum = values[(i + 9) % 10];
    r.f_fused = std::sqrt(2.0) * (i + 1);
    r.f_proximal = -std::exp(1.0) * i;
    r.torque_proximal = 1e-9 / (i + 1);
    r.contacts = i * 7;
    reports.push_back(r);
  }
  return reports;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

TEST(TraceHeader, IsTheDesignColumns) {
  EXPECT_STREQ(trace_header(),
               "t,insertion,rotation,tip_x,tip_y,tip_z,f_collision,f_friction,f_blood,"
               "f_viscous,f_sum,f_fused,f_proximal,torque_proximal,contacts,tip_rotation,"
               "tip_branch");
}

TEST(TraceCsv, RoundTripIsBitExact) {
  TempDir dir;
  const auto reports = awkward_reports();
  const std::string path = dir.file("trace.csv");
  write_trace_csv(path, reports);
  EXPECT_EQ(test::read_file(path).substr(0, std::strlen(trace_header()) + 1),
            std::string(trace_header()) + "\n");
  const auto back = read_trace_csv(path);
  ASSERT_EQ(back.size(), reports.size());
  for (std::size_t i = 0; i < reports.size(); ++i) {
    const StepReport& a = reports[i];
    const StepReport& b = back[i];
    EXPECT_TRUE(same_bits(a.t, b.t)) << i;
    EXPECT_TRUE(same_bits(a.insertion, b.insertion)) << i;
    EXPECT_TRUE(same_bits(a.rotation, b.rotation)) << i;
    for (int k = 0; k < 3; ++k) EXPECT_TRUE(same_bits(a.p_tip[k], b.p_tip[k])) << i;
    EXPECT_TRUE(same_bits(a.f_collision, b.f_collision)) << i;
    EXPECT_TRUE(same_bits(a.f_friction, b.f_friction)) << i;
    EXPECT_TRUE(same_bits(a.f_blood, b.f_blood)) << i;
    EXPECT_TRUE(same_bits(a.f_viscous, b.f_viscous)) << i;
    EXPECT_TRUE(same_bits(a.f_sum, b.f_sum)) << i;
    EXPECT_TRUE(same_bits(a.f_fused, b.f_fused)) << i;
    EXPECT_TRUE(same_bits(a.f_proximal, b.f_proximal)) << i;
    EXPECT_TRUE(same_bits(a.torque_proximal, b.torque_proximal)) << i;
    EXPECT_EQ(a.contacts, b.contacts) << i;
  }
  // writing what was read gives the same bytes
  const std::string again = dir.file("again.csv");
  write_trace_csv(again, back);
  EXPECT_EQ(test::read_file(path), test::read_file(again));
}

TEST(TraceCsv, NotAvailableValuesAreEmptyFieldsAndReadAsNaN) {
  TempDir dir;
  StepReport r;
  r.t = 0.5;
  r.f_blood = std::numeric_limits<double>::quiet_NaN();
  r.f_viscous = std::numeric_limits<double>::quiet_NaN();
  const std::string path = dir.file("ref.csv");
  write_trace_csv(path, {r});
  EXPECT_NE(test::read_file(path).find("0,0,,,0"), std::string::npos) << test::read_file(path);
  const auto back = read_trace_csv(path);
  ASSERT_EQ(back.size(), 1u);
  EXPECT_TRUE(std::isnan(back[0].f_blood));
  EXPECT_TRUE(std::isnan(back[0].f_viscous));
  EXPECT_EQ(back[0].f_collision, 0.0);
}

TEST(TraceCsv, WriteLeavesNoFileWhenTheDirectoryIsMissing) {
  TempDir dir;
  const std::string path = dir.file("no/such/dir/trace.csv");
  const std::string msg = error_of([&] { write_trace_csv(path, awkward_reports()); });
  EXPECT_NE(msg.find(path + ": cannot write"), std::string::npos) << msg;
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
}

TEST(TraceCsv, WriteOverADirectoryFailsAndRemovesTheTemp) {
  TempDir dir;
  const std::string path = dir.file("adir");
  std::filesystem::create_directories(std::filesystem::path(path) / "x");
  const std::string msg = error_of([&] { write_trace_csv(path, awkward_reports()); });
  EXPECT_NE(msg.find(path + ": cannot write"), std::string::npos) << msg;
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  EXPECT_TRUE(std::filesystem::is_directory(path));
}

TEST(TraceCsv, ReadsAReferenceWithOnlyTheRequiredColumnsInAnyOrder) {
  TempDir dir;
  const std::string path = write_file(dir.file("measured.csv"),
                                      "f_friction, t ,f_collision,sensor_raw\n"
                                      "0.25,0.0,1.5,17\r\n"
                                      "0.5,0.001,2.5,18\n"
                                      "\n");
  const auto rows = read_trace_csv(path);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].t, 0.001);
  EXPECT_EQ(rows[1].f_collision, 2.5);
  EXPECT_EQ(rows[1].f_friction, 0.5);
  EXPECT_TRUE(std::isnan(rows[1].f_proximal));
  EXPECT_TRUE(std::isnan(rows[1].insertion));
  EXPECT_EQ(rows[1].contacts, 0);
}

struct BadTrace {
  const char* text;
  const char* message;  // expected after "<path>"
};

class TraceCsvBad : public ::testing::TestWithParam<BadTrace> {};

TEST_P(TraceCsvBad, NamesFileLineAndColumn) {
  TempDir dir;
  const std::string path = write_file(dir.file("bad.csv"), GetParam().text);
  const std::string msg = error_of([&] { read_trace_csv(path); });
  EXPECT_EQ(msg, path + GetParam().message);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, TraceCsvBad,
    ::testing::Values(
        BadTrace{"", ": empty file, expected a header starting with t"},
        BadTrace{"t,f_collision\n0,1\n",
                 ":1: missing required column f_friction (required: t, f_collision, f_friction)"},
        BadTrace{"t,f_collision,f_friction,t\n", ":1: column 4: duplicate column t"},
        BadTrace{"t,f_collision,f_friction\n0,1,2\n0.1,abc,2\n",
                 ":3: column 2 (f_collision): \"abc\" is not a number"},
        BadTrace{"t,f_collision,f_friction\n0,1,nan\n",
                 ":2: column 3 (f_friction): \"nan\" is not finite"},
        BadTrace{"t,f_collision,f_friction\n0,1,1e999\n",
                 ":2: column 3 (f_friction): \"1e999\" is not finite"},
        BadTrace{"t,f_collision,f_friction\n0,,2\n",
                 ":2: column 2 (f_collision): empty value in a required column"},
        BadTrace{"t,f_collision,f_friction\n0,1\n",
                 ":2: expected 3 fields as in the header, got 2"},
        BadTrace{"t,f_collision,f_friction\n0.6,1,2\n0.5,1,2\n",
                 ":3: t = 0.5 s is not after the previous 0.6 s"},
        BadTrace{"t,f_collision,f_friction,contacts\n0,1,2,1.5\n",
                 ":2: column 4 (contacts): 1.5 is not a non-negative integer"}));

TEST(TraceCsv, MissingFileIsAClearError) {
  const std::string msg = error_of([] { read_trace_csv("/nonexistent/ref.csv"); });
  EXPECT_EQ(msg, "/nonexistent/ref.csv: cannot open: No such file or directory");
}

}  // namespace
}  // namespace af
