// The scenario's `task` key (docs/scenario.md "task"): read, checked against the anatomy,
// one-line errors naming the key, the schema's bounds the reader's, the shipped tasks load.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "angioforce/io/scenario.hpp"
#include "io_test_util.hpp"

namespace af {
namespace {

using json = nlohmann::json;
using test::error_of;

int branch_index(const Scenario& sc, const std::string& name) {
  const auto& bs = sc.spec.lumen->centerline().branches;
  for (std::size_t i = 0; i < bs.size(); ++i)
    if (bs[i].name == name) return static_cast<int>(i);
  return -1;
}

TEST(ScenarioTask, ReadsTheTaskWithItsDefaults) {
  const Scenario none = load_scenario("aortic-arch");
  EXPECT_FALSE(none.task.has_value());
  EXPECT_FALSE(none.json.contains("task"));
  const Scenario sc = load_scenario("aortic-arch", {"task.target.branch=left-subclavian"});
  ASSERT_TRUE(sc.task.has_value());
  const TaskSpec& t = *sc.task;
  EXPECT_EQ(t.target_branch, "left-subclavian");
  EXPECT_EQ(t.target_branch_index, branch_index(sc, "left-subclavian"));
  EXPECT_GE(t.target_branch_index, 0);
  EXPECT_EQ(t.name, "Reach left-subclavian");
  EXPECT_EQ(t.target_depth, 0.03);
  EXPECT_EQ(t.tolerance, 0.01);
  EXPECT_EQ(t.time_allowed, 300.0);
  EXPECT_EQ(t.wall_force_limit, 0.5);
  EXPECT_EQ(t.hold_time, 1.0);
  // the resolved scenario spells the defaults out
  EXPECT_EQ(sc.json["task"]["target"]["depth_m"], 0.03);
  EXPECT_EQ(sc.json["task"]["hold_s"], 1.0);
  EXPECT_EQ(sc.json["task"]["name"], "Reach left-subclavian");
  const Scenario again = load_scenario_text(sc.json.dump());
  ASSERT_TRUE(again.task.has_value());
  EXPECT_EQ(again.task->target_branch_index, t.target_branch_index);
}

TEST(ScenarioTask, ErrorsNameTheKey) {
  auto err = [](std::vector<std::string> sets) {
    return error_of([&] { load_scenario("aortic-arch", sets); });
  };
  const std::string bad = err({"task.target.branch=left-subclavain"});
  EXPECT_EQ(bad.rfind("aortic-arch.json: task.target.branch = \"left-subclavain\" names no branch "
                      "of the vessel (branches: right-external-iliac, ",
                      0),
            0u)
      << bad;
  EXPECT_EQ(bad.find('\n'), std::string::npos);
  EXPECT_EQ(
      err({"task.time_allowed_s=10"})
          .rfind("aortic-arch.json: task.target.branch is required (a centerline branch: ", 0),
      0u);
  EXPECT_EQ(err({"task.target.branch=left-subclavian", "task.target.tolerance_m=0"}),
            "aortic-arch.json: task.target.tolerance_m = 0 must be in (0, 0.1]");
  EXPECT_EQ(err({"task.target.branch=left-subclavian", "task.time_allowed_s=-1"}),
            "aortic-arch.json: task.time_allowed_s = -1 must be in (0, 3600]");
  EXPECT_EQ(err({"task.target.branch=left-subclavian", "task.wall_force_limit_n=0"}),
            "aortic-arch.json: task.wall_force_limit_n = 0 must be in (0, 100]");
  EXPECT_EQ(err({"task.target.branch=left-subclavian", "task.hold_s=\"1\""}),
            "aortic-arch.json: task.hold_s = \"1\" must be a number");
  EXPECT_EQ(err({"task.target.branch=left-subclavian", "task.time_allowed_s=5", "task.hold_s=5"}),
            "aortic-arch.json: task.hold_s = 5 must be less than task.time_allowed_s = 5");
  EXPECT_EQ(err({"task.target.branch=left-subclavian", "task.target.depth_m=-0.001"})
                .rfind("aortic-arch.json: task.target.depth_m = -0.001 must be in [0, ", 0),
            0u);
  EXPECT_EQ(err({"task.target.branch=left-subclavian", "task.goal=1"})
                .rfind("aortic-arch.json: unknown key task.goal (from --set task.goal=1); known "
                       "keys here: ",
                       0),
            0u);
  EXPECT_EQ(err({"task=3"}), "aortic-arch.json: task must be an object, got 3");
}

TEST(ScenarioTask, DepthMustLieInTheBranch) {
  // the target depth is checked against the branch's own length
  const Scenario sc = load_scenario("aortic-arch", {"task.target.branch=left-subclavian"});
  const double len = branch_length(
      sc.spec.lumen->centerline().branches[static_cast<std::size_t>(sc.task->target_branch_index)]);
  EXPECT_GT(len, 0.03);
  EXPECT_NO_THROW(load_scenario("aortic-arch", {"task.target.branch=left-subclavian",
                                                "task.target.depth_m=" + json(len).dump()}));
  const std::string past = json(std::nextafter(len, 1.0)).dump();
  const std::string msg = error_of([&] {
    load_scenario("aortic-arch",
                  {"task.target.branch=left-subclavian", "task.target.depth_m=" + past});
  });
  EXPECT_EQ(msg, "aortic-arch.json: task.target.depth_m = " + past + " must be in [0, " +
                     json(len).dump() + "]");
}

// the schema's bounds of task are the reader's: just past each bound is refused naming the key
TEST(ScenarioTask, SchemaBoundsAgreeWithTheReader) {
  const json schema = json::parse(test::read_file(AF_SOURCE_DIR "/docs/scenario.schema.json"));
  const json& task = schema.at(json::json_pointer("/$defs/task"));
  int checked = 0;
  auto check = [&](const json& props, const std::string& prefix) {
    for (const auto& [key, s] : props.items()) {
      std::vector<double> outside;
      if (s.contains("minimum"))
        outside.push_back(std::nextafter(s["minimum"].get<double>(), -1.0));
      if (s.contains("exclusiveMinimum")) outside.push_back(s["exclusiveMinimum"].get<double>());
      if (s.contains("maximum"))
        outside.push_back(std::nextafter(s["maximum"].get<double>(), 1e300));
      if (s.contains("exclusiveMaximum")) outside.push_back(s["exclusiveMaximum"].get<double>());
      for (double v : outside) {
        const std::string k = prefix + key;
        // hold_s past 60 also exceeds time_allowed_s unless that is raised
        const std::vector<std::string> sets = {"task.target.branch=left-subclavian",
                                               "task.time_allowed_s=600", k + "=" + json(v).dump()};
        const std::string msg = error_of([&] { load_scenario("aortic-arch", sets); });
        EXPECT_NE(msg.find(k + " = "), std::string::npos) << k << " " << v << ": " << msg;
        ++checked;
      }
    }
  };
  check(task.at("properties"), "task.");
  check(task.at("properties").at("target").at("properties"), "task.target.");
  EXPECT_EQ(checked, 9);  // depth_m >= 0, and both bounds of the other four
}

// every shipped task loads and names a branch of its vessel
TEST(ScenarioTask, ShippedTasksLoad) {
  int arch_tasks = 0;
  for (const auto& [name, desc] : builtin_scenarios()) {
    const Scenario sc = load_scenario(name);
    if (!sc.task) continue;
    SCOPED_TRACE(name);
    EXPECT_EQ(sc.task->target_branch_index, branch_index(sc, sc.task->target_branch));
    if (sc.spec.name.rfind("arch-", 0) == 0) ++arch_tasks;
  }
  EXPECT_GE(arch_tasks, 3);
  for (const char* f :
       {"/scenarios/ct/abdominal-aorta.json", "/scenarios/ct/carotid-bifurcation.json"}) {
    SCOPED_TRACE(f);
    const Scenario sc = load_scenario(std::string(AF_SOURCE_DIR) + f);
    ASSERT_TRUE(sc.task.has_value());
    EXPECT_EQ(sc.task->target_branch_index, branch_index(sc, sc.task->target_branch));
  }
}

}  // namespace
}  // namespace af
