#include "instrument_set.hpp"

#include <algorithm>

namespace af::detail {

WallForce calc_set_wall_force(const SetScene& set) noexcept {
  WallForce out;
  const int n = set.model.size();
  for (int k = 0; k < n; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    const State& s = set.state.s[kk];
    const std::vector<double>& arc = set.node_arc[kk];
    // depth from the access port beyond which a node of k is outside the one around it
    const double outer_tip = k == 0 ? -1e300 : set.state.s[kk - 1].input.insertion;
    const std::size_t m = std::min({s.contact.size(), s.x.size(), arc.size()});
    for (std::size_t i = 0; i < m; ++i) {
      if (s.input.insertion - arc[i] <= outer_tip) continue;  // inside the outer's lumen
      const double f = s.contact[i].normal_force;
      if (f > out.force) {
        out.force = f;
        out.at = s.x[i];
      }
    }
  }
  return out;
}

void copy_set_nodes(const SetScene& set, Snapshot& snap) noexcept {
  int at = 0;
  const int n = std::min(set.model.size(), kMaxSnapshotInstruments);
  for (int k = 0; k < n; ++k) {
    const State& s = set.state.s[static_cast<std::size_t>(k)];
    InstrumentSnapshot& is = snap.instruments[static_cast<std::size_t>(k)];
    const int nk = std::min<int>(static_cast<int>(s.x.size()), kMaxSnapshotNodes - at);
    is.first_node = at;
    is.n_nodes = nk;
    for (int i = 0; i < nk; ++i) {
      const auto ii = static_cast<std::size_t>(i);
      const Vec3& x = s.x[ii];
      const auto j = static_cast<std::size_t>(at + i);
      snap.x[j] = {static_cast<float>(x.x()), static_cast<float>(x.y()), static_cast<float>(x.z())};
      snap.contact_force[j] =
          ii < s.contact.size() ? static_cast<float>(s.contact[ii].normal_force) : 0.0f;
    }
    at += nk;
  }
  snap.n_nodes = at;
}

}  // namespace af::detail
