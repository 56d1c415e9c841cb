#include <gtest/gtest.h>
#include <sys/stat.h>

#include "angioforce/io/scenario.hpp"
#include "angioforce/io/trace.hpp"
#include "io_test_util.hpp"

namespace af {
namespace {

using test::error_of;
using test::TempDir;
using test::write_file;

TEST(TrajectoryCsv, ReadsSamplesSkippingCommentsAndBlankLines) {
  TempDir dir;
  const std::string path = write_file(dir.file("t.csv"),
                                      "# push then twist\n"
                                      "t,insertion,rotation\n"
                                      "0,0,0\n"
                                      "\n"
                                      "0.5, 0.0025 ,+0.1\r\n"
                                      "1.25,0.004,-3.14159\n");
  const Trajectory tr = load_trajectory_csv(path);
  ASSERT_EQ(tr.t.size(), 3u);
  EXPECT_EQ(tr.t[2], 1.25);
  EXPECT_EQ(tr.insertion[1], 0.0025);
  EXPECT_EQ(tr.rotation[1], 0.1);
  EXPECT_EQ(tr.rotation[2], -3.14159);
}

struct BadTrajectory {
  const char* text;
  const char* message;  // expected after "<path>"
};

class TrajectoryCsvBad : public ::testing::TestWithParam<BadTrajectory> {};

TEST_P(TrajectoryCsvBad, NamesFileAndLine) {
  TempDir dir;
  const std::string path = write_file(dir.file("t.csv"), GetParam().text);
  EXPECT_EQ(error_of([&] { load_trajectory_csv(path); }), path + GetParam().message);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, TrajectoryCsvBad,
    ::testing::Values(
        BadTrajectory{"", ": empty file, expected the header t,insertion,rotation"},
        BadTrajectory{"t,insertion,rotation\n", ": no samples after the header"},
        BadTrajectory{
            "time,insertion,rotation\n0,0,0\n",
            ":1: expected the header t,insertion,rotation, got \"time,insertion,rotation\""},
        BadTrajectory{"t,insertion,rotation\n0,0,0\n0.1,x,0\n",
                      ":3: column 2 (insertion): \"x\" is not a number"},
        BadTrajectory{"t,insertion,rotation\n0,0,inf\n",
                      ":2: column 3 (rotation): \"inf\" is not finite"},
        BadTrajectory{"t,insertion,rotation\n0,0\n",
                      ":2: expected 3 fields (t,insertion,rotation), got 2"},
        BadTrajectory{"t,insertion,rotation\n-1,0,0\n", ":2: t = -1 s must be >= 0"},
        BadTrajectory{"t,insertion,rotation\n0,0,0\n0.2,0,0\n0.3,0,0\n0.4,0,0\n0.6,0,0\n0.5,0,0\n",
                      ":7: t = 0.5 s is not after the previous 0.6 s"},
        BadTrajectory{"t,insertion,rotation\n0,0,0\n0,0.1,0\n",
                      ":3: t = 0 s is not after the previous 0 s"}));

TEST(TrajectoryCsv, MissingFileIsAClearError) {
  EXPECT_EQ(error_of([] { load_trajectory_csv("/nonexistent/t.csv"); }),
            "/nonexistent/t.csv: cannot open: No such file or directory");
}

TEST(TrajectoryCsv, SpecialFilesAreRefused) {
  TempDir dir;
  const std::string zero = dir.file("zero.csv");
  std::filesystem::create_symlink("/dev/zero", zero);
  EXPECT_EQ(error_of([&] { load_trajectory_csv(zero); }),
            zero + ": cannot read: is a character device, not a regular file");
  const std::string fifo = dir.file("fifo.csv");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_EQ(error_of([&] { load_trajectory_csv(fifo); }),
            fifo + ": cannot read: is a FIFO, not a regular file");
  EXPECT_EQ(error_of([&] { read_trace_csv(fifo); }),
            fifo + ": cannot read: is a FIFO, not a regular file");
}

TEST(SetTrajectoryCsv, ReadsOneTrajectoryPerInstrumentAndNamesBadLines) {
  TempDir dir;
  const std::string path = write_file(dir.file("set.csv"),
                                      "t,insertion_0,rotation_0,insertion_1,rotation_1\n"
                                      "0,0,0,0,0\n"
                                      "1.5,0.01,0.2,0.03,-0.4\n");
  const std::vector<Trajectory> set = load_set_trajectory_csv(path, 2);
  ASSERT_EQ(set.size(), 2u);
  ASSERT_EQ(set[1].t.size(), 2u);
  EXPECT_EQ(set[0].t[1], 1.5);
  EXPECT_EQ(set[1].t[1], 1.5);
  EXPECT_EQ(set[0].insertion[1], 0.01);
  EXPECT_EQ(set[0].rotation[1], 0.2);
  EXPECT_EQ(set[1].insertion[1], 0.03);
  EXPECT_EQ(set[1].rotation[1], -0.4);
  // the single-instrument header is not a set's, and a set's values are range-checked per column
  EXPECT_EQ(error_of([&] { load_set_trajectory_csv(path, 3); }),
            path +
                ":1: expected the header t,insertion_0,rotation_0,insertion_1,rotation_1,"
                "insertion_2,rotation_2, got \"t,insertion_0,rotation_0,insertion_1,rotation_1\"");
  const std::string far = write_file(dir.file("far.csv"),
                                     "t,insertion_0,rotation_0,insertion_1,rotation_1\n"
                                     "0,0,0,20,0\n");
  EXPECT_EQ(error_of([&] { load_set_trajectory_csv(far, 2); }),
            far + ":2: insertion_1 = 20 m must be in [-10, 10]");
}

}  // namespace
}  // namespace af
