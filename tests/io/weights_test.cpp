#include <gtest/gtest.h>

#include "angioforce/io/scenario.hpp"
#include "io_test_util.hpp"

namespace af {
namespace {

using test::error_of;
using test::TempDir;
using test::write_file;

TEST(WeightsJson, ReadsTheCalibrateOutput) {
  TempDir dir;
  const std::string path = write_file(dir.file("weights.json"), R"({
    "format": "angioforce-weights", "version": 1,
    "weights": {"collision": 0.856, "friction": 0.144},
    "used": {"collision": true, "friction": true, "blood": false, "viscous": false},
    "variances_N2": {"collision": 1e-4}, "sigma2_min_N2": 2.5e-5,
    "provenance": {"scenario": "bend"}
  })");
  const FusionWeights w = load_weights_json(path);
  EXPECT_EQ(w.w[0], 0.856);
  EXPECT_EQ(w.w[1], 0.144);
  EXPECT_EQ(w.w[2], 0.0);
  EXPECT_TRUE(w.used[0] && w.used[1] && !w.used[2] && !w.used[3]);
  ASSERT_TRUE(w.sigma2_min.has_value());
  EXPECT_EQ(*w.sigma2_min, 2.5e-5);
  EXPECT_EQ(w.source, path);
}

TEST(WeightsJson, UsedDefaultsToTheComponentsThatHaveWeights) {
  TempDir dir;
  const std::string path =
      write_file(dir.file("w.json"), R"({"weights": {"friction": 0.25, "blood": 0.75}})");
  const FusionWeights w = load_weights_json(path);
  EXPECT_TRUE(!w.used[0] && w.used[1] && w.used[2] && !w.used[3]);
  EXPECT_FALSE(w.sigma2_min.has_value());
}

TEST(WeightsJson, BadContentNamesFileAndKey) {
  TempDir dir;
  auto err = [&](const std::string& text) {
    const std::string path = write_file(dir.file("w.json"), text);
    std::string msg = error_of([&] { load_weights_json(path); });
    return msg.substr(0, path.size()) == path ? msg.substr(path.size()) : msg;
  };
  EXPECT_EQ(err(R"({"weights": {"colision": 1.0}})"),
            ": unknown key weights.colision (known: collision, friction, blood, viscous)");
  EXPECT_EQ(err(R"({"weights": {"collision": "x"}})"),
            ": weights.collision = \"x\" must be a finite number");
  EXPECT_EQ(err(R"({"used": {}})"),
            ": missing \"weights\" object {\"collision\": W, \"friction\": W, ...}");
  EXPECT_EQ(err("{\"weights\": {\n\"collision\": 1.0,\n}}"),
            ":3:1: syntax error while parsing "
            "object key - unexpected '}'; expected string literal");
  // the sum over the used components must be 1 (fusion's weights_given)
  EXPECT_NE(err(R"({"weights": {"collision": 0.5, "friction": 0.2}})").find("sum"),
            std::string::npos);
}

TEST(WeightsJson, DeepNestingAndSpecialFilesAreClearErrors) {
  TempDir dir;
  const std::string deep =
      write_file(dir.file("deep.json"), "{\"weights\": " + std::string(100000, '[') + "}");
  EXPECT_EQ(error_of([&] { load_weights_json(deep); }),
            deep + ":1:76: JSON nested deeper than 64 levels");
  const std::string zero = dir.file("zero.json");
  std::filesystem::create_symlink("/dev/zero", zero);
  EXPECT_EQ(error_of([&] { load_weights_json(zero); }),
            zero + ": cannot read: is a character device, not a regular file");
}

}  // namespace
}  // namespace af
