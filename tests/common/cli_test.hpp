#pragma once
// The fixture of the end-to-end CLI tests: a fresh temporary folder per test, and `run`, which
// starts the built `angioforce` (AF_CLI_PATH) with its stdout and stderr captured.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace af::test {

inline std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::temp_directory_path() /
           ("af_cli_" + std::string(info->test_suite_name()) + "_" + info->name() + "_" +
            std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }

  std::string file(const std::string& name) const { return (dir_ / name).string(); }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(file(name), std::ios::binary) << text;
    return file(name);
  }

  // runs `angioforce <args>` (args are passed through the shell: quote as needed)
  int run(const std::string& args) {
    const std::string cmd = std::string("'") + AF_CLI_PATH + "' " + args + " > '" + file("stdout") +
                            "' 2> '" + file("stderr") + "' < /dev/null";
    const int status = std::system(cmd.c_str());
    out_ = read_file(file("stdout"));
    err_ = read_file(file("stderr"));
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

  // exit 1 with exactly one line "angioforce: error: ..." holding `fragment`
  void expect_one_line_error(int rc, const std::string& fragment) {
    EXPECT_EQ(rc, 1) << err_;
    EXPECT_EQ(err_.rfind("angioforce: error: ", 0), 0u) << err_;
    EXPECT_NE(err_.find(fragment), std::string::npos) << err_;
    ASSERT_FALSE(err_.empty());
    EXPECT_EQ(err_.find('\n'), err_.size() - 1) << "not one line: " << err_;
  }

  std::filesystem::path dir_;
  std::string out_;
  std::string err_;
};

}  // namespace af::test
