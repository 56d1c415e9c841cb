// The haptic path allocates nothing: count every global operator new during steps in contact.
#include <gtest/gtest.h>

#include <memory>

#include "../common/alloc_counter.hpp"
#include "angioforce/sim/model.hpp"
#include "angioforce/vessel/tube_lumen.hpp"

namespace af {
namespace {

TEST(Step, AllocatesNothingInContact) {
  BendParams bp;
  Phantom ph = make_bend(bp);
  ModelSpec spec;
  spec.lumen = std::make_shared<TubeLumen>(ph.tree);
  spec.access = ph.access;
  spec.instrument = instrument_preset("paper-catheter");
  spec.instrument.length = 0.2;
  spec.instrument.n_nodes = 200;
  const Model m = build_model(spec);
  State s = make_state(m);
  Workspace w = make_workspace(m);
  // push until the tip is well into the bend and touching
  double q = 0.0;
  while (s.report.contacts == 0 && q < 0.15) {
    q += 1e-4;
    step(m, s, w, DeviceInput{q, 0.0});
  }
  ASSERT_GT(s.report.contacts, 0) << "the catheter never touched the bend";
  EXPECT_EQ(allocations_during([&] {
              for (int j = 0; j < 500; ++j) {
                q += 1e-4;
                step(m, s, w, DeviceInput{q, 0.01 * j});
              }
            }),
            0);
  EXPECT_GT(s.report.contacts, 0);
}

}  // namespace
}  // namespace af
