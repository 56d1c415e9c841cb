// `angioforce inspect` end to end on the shared CT data: what it reports must match the data
// README (counts, open ends), and bad input is one clear line with exit code 1.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace {

namespace fs = std::filesystem;

struct Result {
  int code = -1;
  std::string out, err;
};

Result inspect(const std::string& args) {
  const fs::path dir = fs::temp_directory_path() / ("af_inspect_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string cmd = std::string("'") + AF_CLI_PATH + "' inspect " + args + " > '" +
                          (dir / "out").string() + "' 2> '" + (dir / "err").string() +
                          "' < /dev/null";
  const int status = std::system(cmd.c_str());
  auto slurp = [](const fs::path& p) {
    std::ifstream in(p);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  Result r{WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(dir / "out"), slurp(dir / "err")};
  fs::remove_all(dir);
  return r;
}

const std::string kData = std::string(AF_DATA_DIR) + "/vessels/";

TEST(InspectCli, CarotidCountsAndOpenEndsMatchTheDataReadme) {
  const Result r = inspect("'" + kData + "carotid-bifurcation/carotids.stl' --units mm");
  ASSERT_EQ(r.code, 0) << r.err;
  // data README: 1,164 vertices / 2,289 triangles, 3 open ends, no centerline supplied
  EXPECT_NE(r.out.find("1164 after welding"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("2289 kept"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("open ends:  3"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("computed from the surface"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("branches:   3"), std::string::npos) << r.out;
}

TEST(InspectCli, AortaCountsMatchTheDataReadme) {
  const Result r =
      inspect("'" + kData + "abdominal-aorta-vmtk/aorta-surface-open-ends.stl' --units mm");
  ASSERT_EQ(r.code, 0) << r.err;
  // data README: 6,068 vertices / 11,887 triangles, 3 open ends
  EXPECT_NE(r.out.find("6068 after welding"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("11887 kept"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("open ends:  3"), std::string::npos) << r.out;
}

TEST(InspectCli, BuiltInScenarioNamesAreAcceptedAndListTheirBranches) {
  // like `simulate`, a built-in name is not a file with no extension
  const Result r = inspect("aortic-arch");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("aortic-arch (built-in)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("left-common-carotid"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("brachiocephalic-trunk"), std::string::npos) << r.out;
  const Result u = inspect("aortic-arch --units mm");
  EXPECT_EQ(u.code, 1);
  EXPECT_NE(u.err.find("--units is for a mesh file"), std::string::npos) << u.err;
}

TEST(InspectCli, MissingFileIsOneLineErrorNamingIt) {
  const Result r = inspect("/nonexistent/vessel.stl --units mm");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("angioforce: error: /nonexistent/vessel.stl"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
}

}  // namespace
