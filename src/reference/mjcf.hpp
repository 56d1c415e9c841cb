#pragma once
// Internal: the MJCF builder of the reference model and what the simulator needs to know about
// the model it built (which geoms are wall, sheath or wire; the mapped contact parameters).

#include <string>
#include <vector>

#include "angioforce/reference/reference.hpp"

namespace af::reference_detail {

/// Wall faces carry their sector in geom_user (one-face contact filter): radial direction (3),
/// a point on the piece's axis (3), the axis (3), cos(pi / sides) (1). Other geoms: zeros.
constexpr int kSectorUserSize = 10;

/// What a geom of the reference model is, by its name prefix.
enum class GeomKind { kOther, kWire, kSoftWall, kStiffWall, kSheath };

/// The mapped parameters (SI, force space) and the chain layout; docs/reference-engine.md.
struct ChainLayout {
  int n_segments = 0;
  double segment_length = 0.0;     ///< [m] l
  double chain_length = 0.0;       ///< [m] N l
  double segment_mass = 0.0;       ///< [kg] rho A l
  double k_soft = 0.0;             ///< [N/m] per capsule: (E S / X) l / (2 r) (paper eq. 2)
  double d_soft = 0.0;             ///< [N s/m] per capsule: zeta 2 sqrt(K m)
  double k_stiff = 0.0;            ///< [N/m] extra per capsule beyond max_deformation (may be 0)
  double d_stiff = 0.0;            ///< [N s/m]
  double impedance = 0.0;          ///< [-] MuJoCo solimp d (constant)
  double inv_weight = 0.0;         ///< [1/kg] the body_invweight0 every capsule is given
  Vec3 direction = Vec3::UnitX();  ///< unit access direction
  Vec3 access = Vec3::Zero();      ///< [m] access point
};

/// Chain layout for the model and options (validates both; throws std::invalid_argument).
ChainLayout calc_layout(const Model& m, const ReferenceOptions& opt, double max_insertion);

/// One file of the MJCF model (name as the <include> refers to it, and its text).
struct MjcfFile {
  std::string name;
  std::string text;
};

/// The model: the main file and, for long chains, the files it includes (each continues the
/// capsule chain of the one before: one body tree nested deeper than the XML parser allows).
struct MjcfFiles {
  std::string main;
  std::vector<MjcfFile> includes;
  /// the main file followed by each included file after a comment naming it (for reading)
  std::string joined() const;
};

/// The MJCF text; geom names carry their kind ("wire", "soft", "stiff", "sheath" prefixes).
MjcfFiles make_mjcf(const Model& m, const ReferenceOptions& opt, const ChainLayout& c);

GeomKind geom_kind_from_name(const char* name) noexcept;

}  // namespace af::reference_detail
