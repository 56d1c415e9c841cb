#pragma once
// Lumens for engine tests that need no vessel: free space (no wall anywhere).
#include "angioforce/vessel/lumen.hpp"

namespace af::test {

/// A lumen with a wall so far away that nothing ever touches it; no flow.
class FreeSpaceLumen final : public Lumen {
 public:
  void query_batch(std::span<const Vec3> points, std::span<LumenSample> out,
                   std::span<std::int32_t>) const noexcept override {
    for (std::size_t i = 0; i < points.size(); ++i) {
      out[i] = LumenSample{};
      out[i].clearance = 1.0e3;
      out[i].radius = 1.0e3;
      out[i].wall_thickness = 4e-4;
    }
  }
  const CenterlineTree& centerline() const noexcept override { return tree_; }
  void bounds(Vec3& lo, Vec3& hi) const noexcept override {
    lo = Vec3::Constant(-1e3);
    hi = Vec3::Constant(1e3);
  }

 private:
  CenterlineTree tree_;
};

}  // namespace af::test
