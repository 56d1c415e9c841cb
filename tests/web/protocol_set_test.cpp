// The state frame of an instrument set and the "instrument" message (docs/training-view.md
// "Instrument sets"): a set's frame carries every instrument and decodes to what was encoded; a
// single instrument's frame is unchanged; damaged set parts are refused.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "angioforce/web/protocol.hpp"

namespace af::web {
namespace {

Snapshot set_snapshot() {
  Snapshot s;
  s.tick = 42;
  s.n_nodes = 7;
  for (int i = 0; i < 7; ++i) {
    s.x[static_cast<std::size_t>(i)] = {0.01f * static_cast<float>(i), 0.0f, -0.1f};
    s.contact_force[static_cast<std::size_t>(i)] = 0.5f * static_cast<float>(i);
  }
  s.n_instruments = 2;
  s.driven = 1;
  s.instruments[0].first_node = 0;
  s.instruments[0].n_nodes = 4;
  s.instruments[0].report.insertion = 0.25;
  s.instruments[0].report.f_proximal = -1.5;
  s.instruments[0].report.contacts = 3;
  s.instruments[0].force_command = -0.75;
  s.instruments[0].tip_branch_index = 2;
  s.instruments[1].first_node = 4;
  s.instruments[1].n_nodes = 3;
  s.instruments[1].report.insertion = 0.5;
  s.instruments[1].report.rotation = -1.0;
  s.instruments[1].report.p_tip = Vec3(0.01, 0.02, 0.03);
  s.instruments[1].device_normal_force = 2.5;
  s.instruments[1].insertion_speed = 0.02;
  s.report = s.instruments[1].report;
  return s;
}

TEST(StateFrameSet, ASetsFrameCarriesEveryInstrumentAndDecodesToWhatWasEncoded) {
  const Snapshot s = set_snapshot();
  const std::string b = encode_state(s);
  EXPECT_EQ(b.size(), kStateHeaderBytes + 16 * 7 + instrument_part_bytes(2));
  EXPECT_EQ(instrument_scalar_names().size(), static_cast<std::size_t>(kInstrumentScalars));
  const auto d = decode_state(b);
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->n_instruments, 2);
  EXPECT_EQ(d->driven, 1);
  for (int k = 0; k < 2; ++k) {
    const auto i = static_cast<std::size_t>(k);
    const InstrumentSnapshot &a = s.instruments[i], &c = d->instruments[i];
    EXPECT_EQ(c.first_node, a.first_node);
    EXPECT_EQ(c.n_nodes, a.n_nodes);
    EXPECT_EQ(c.report.insertion, a.report.insertion);
    EXPECT_EQ(c.report.rotation, a.report.rotation);
    EXPECT_EQ(c.report.f_proximal, a.report.f_proximal);
    EXPECT_EQ(c.report.contacts, a.report.contacts);
    EXPECT_EQ(c.report.p_tip, a.report.p_tip);
    EXPECT_EQ(c.force_command, a.force_command);
    EXPECT_EQ(c.device_normal_force, a.device_normal_force);
    EXPECT_EQ(c.insertion_speed, a.insertion_speed);
    EXPECT_EQ(c.tip_branch_index, a.tip_branch_index);
  }
  EXPECT_EQ(d->x[5], s.x[5]);
  EXPECT_EQ(d->contact_force[6], s.contact_force[6]);
}

TEST(StateFrameSet, ASingleInstrumentsFrameHasNoSetPart) {
  Snapshot s = set_snapshot();
  s.n_instruments = 1;
  const std::string b = encode_state(s);
  EXPECT_EQ(b.size(), kStateHeaderBytes + 16 * 7);
  const auto d = decode_state(b);
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->n_instruments, 1);
}

TEST(StateFrameSet, ADamagedSetPartIsRefused) {
  const std::string b = encode_state(set_snapshot());
  EXPECT_FALSE(decode_state(b.substr(0, b.size() - 1)).has_value());  // cut short
  std::string bad = b;
  bad[kStateHeaderBytes + 16 * 7] = 9;  // 9 instruments
  EXPECT_FALSE(decode_state(bad).has_value());
  bad = b;
  bad[kStateHeaderBytes + 16 * 7 + 8 + 168 + 4] = 100;  // instrument 1: nodes past the frame
  EXPECT_FALSE(decode_state(bad).has_value());
}

TEST(ClientMessageSet, TheInstrumentMessageTakesAnIndexInRange) {
  const std::vector<std::string> names{"aortic-arch"};
  std::string error;
  const auto m = decode_client_message(R"({"type":"instrument","index":2})", names, error);
  ASSERT_TRUE(m.has_value()) << error;
  EXPECT_EQ(m->command.type, UiCommand::Type::kInstrument);
  EXPECT_EQ(m->command.instrument, 2);
  for (const char* bad :
       {R"({"type":"instrument"})", R"({"type":"instrument","index":3})",
        R"({"type":"instrument","index":-1})", R"({"type":"instrument","index":1.5})",
        R"({"type":"instrument","index":"1"})", R"({"type":"instrument","index":1,"x":0})"}) {
    error.clear();
    EXPECT_FALSE(decode_client_message(bad, names, error).has_value()) << bad;
    EXPECT_FALSE(error.empty()) << bad;
    EXPECT_EQ(error.find('\n'), std::string::npos);
  }
}

TEST(SceneMessageSet, TheSceneListsEveryInstrumentWithItsKind) {
  SceneInfo info;
  info.instruments = {{"catheter-5fr-cobra2", true, 0.8e-3, 0.5e-3, 1.0, 200},
                      {"guidewire-035-angled", false, 0.45e-3, 0.0, 1.5, 200}};
  const auto j = nlohmann::json::parse(encode_scene(info));
  ASSERT_EQ(j["instruments"].size(), 2u);
  EXPECT_EQ(j["instruments"][0]["kind"], "catheter");
  EXPECT_EQ(j["instruments"][1]["kind"], "guidewire");
  EXPECT_EQ(j["instruments"][0]["radius"], 0.8e-3);
}

}  // namespace
}  // namespace af::web
