#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "angioforce/vessel/tube_lumen.hpp"

namespace af {
namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

// phantom parameters are validated up front so that a bad value names itself
void require(bool ok, const char* phantom, const char* field, double value, const char* rule) {
  if (!ok)
    throw std::invalid_argument(std::string(phantom) + ": " + field + " = " + num(value) + " " +
                                rule);
}
void require_positive(const char* phantom, const char* field, double value) {
  require(std::isfinite(value) && value > 0.0, phantom, field, value, "must be finite and > 0");
}
void require_nonnegative(const char* phantom, const char* field, double value) {
  require(std::isfinite(value) && value >= 0.0, phantom, field, value, "must be finite and >= 0");
}

// append a point with its radius and wall thickness
void push(Branch& b, const Vec3& p, double r, double w) {
  b.points.push_back(p);
  b.radius.push_back(r);
  b.wall_thickness.push_back(w);
}

// number of equal pieces of at most `max_piece` covering `length` (at least 1)
int pieces(double length, double max_piece) {
  return std::max(1, static_cast<int>(std::ceil(length / max_piece - 1e-9)));
}

// inlet/outlet tubes are sampled at this spacing (straight, so only for arc-length granularity)
constexpr double kStraightSpacing = 0.01;  // [m]

}  // namespace

Phantom make_straight(const StraightParams& p) {
  require_positive("straight", "length", p.length);
  require_positive("straight", "radius", p.radius);
  require_positive("straight", "wall_thickness", p.wall_thickness);
  require_nonnegative("straight", "flow_rate", p.flow_rate);

  Phantom ph;
  Branch b;
  b.name = "tube";
  const int n = pieces(p.length, kStraightSpacing);
  for (int i = 0; i <= n; ++i)
    push(b, Vec3(p.length * static_cast<double>(i) / n, 0.0, 0.0), p.radius, p.wall_thickness);
  b.flow_rate = p.flow_rate;
  ph.tree.branches.push_back(std::move(b));
  ph.access = AccessPort{Vec3::Zero(), Vec3::UnitX()};
  ph.description = "straight tube, R = " + num(p.radius * 1e3) + " mm, " + num(p.length * 1e3) +
                   " mm long along +x, access at the origin";
  validate(ph.tree);
  return ph;
}

Phantom make_stenosis(const StenosisParams& p) {
  require_positive("stenosis", "length", p.length);
  require_positive("stenosis", "radius", p.radius);
  require_positive("stenosis", "wall_thickness", p.wall_thickness);
  require(std::isfinite(p.severity) && p.severity >= 0.0 && p.severity <= 0.95, "stenosis",
          "severity", p.severity, "must be in [0, 0.95]");
  require_positive("stenosis", "stenosis_length", p.stenosis_length);
  require(std::isfinite(p.center) && p.center - 0.5 * p.stenosis_length > 0.0 &&
              p.center + 0.5 * p.stenosis_length < p.length,
          "stenosis", "center", p.center, "must leave the stenosis inside (0, length)");
  require_nonnegative("stenosis", "flow_rate", p.flow_rate);

  // radius profile: R (1 - severity (1 + cos(2 pi (x - center) / L)) / 2) inside the stenosis
  const double x0 = p.center - 0.5 * p.stenosis_length, x1 = p.center + 0.5 * p.stenosis_length;
  auto radius_at = [&](double x) {
    if (x <= x0 || x >= x1) return p.radius;
    const double c = std::cos(2.0 * kPi * (x - p.center) / p.stenosis_length);
    return p.radius * (1.0 - 0.5 * p.severity * (1.0 + c));
  };

  Phantom ph;
  Branch b;
  b.name = "tube";
  // coarse before, 0.5 mm (an even number of pieces, so the throat is a point) inside, coarse
  const int n0 = pieces(x0, kStraightSpacing);
  for (int i = 0; i < n0; ++i) {
    const double x = x0 * static_cast<double>(i) / n0;
    push(b, Vec3(x, 0, 0), radius_at(x), p.wall_thickness);
  }
  int ns = pieces(p.stenosis_length, 0.5e-3);
  ns += ns % 2;
  for (int i = 0; i < ns; ++i) {
    const double x = i == ns / 2 ? p.center : x0 + p.stenosis_length * static_cast<double>(i) / ns;
    push(b, Vec3(x, 0, 0), radius_at(x), p.wall_thickness);
  }
  const int n1 = pieces(p.length - x1, kStraightSpacing);
  for (int i = 0; i <= n1; ++i) {
    const double x = x1 + (p.length - x1) * static_cast<double>(i) / n1;
    push(b, Vec3(x, 0, 0), radius_at(x), p.wall_thickness);
  }
  b.flow_rate = p.flow_rate;
  ph.tree.branches.push_back(std::move(b));
  ph.access = AccessPort{Vec3::Zero(), Vec3::UnitX()};
  ph.description = "straight tube R = " + num(p.radius * 1e3) + " mm with a " +
                   num(p.severity * 100.0) + " % cosine stenosis " + num(p.stenosis_length * 1e3) +
                   " mm long at x = " + num(p.center * 1e3) + " mm";
  validate(ph.tree);
  return ph;
}

Phantom make_bend(const BendParams& p) {
  require_positive("bend", "inlet_length", p.inlet_length);
  require_positive("bend", "bend_radius", p.bend_radius);
  require(std::isfinite(p.bend_angle) && p.bend_angle > 0.0 && p.bend_angle <= kPi, "bend",
          "bend_angle", p.bend_angle, "rad must be in (0, pi]");
  require_positive("bend", "outlet_length", p.outlet_length);
  require_positive("bend", "radius", p.radius);
  require(p.radius < p.bend_radius, "bend", "radius", p.radius,
          "m must be smaller than bend_radius");
  require_positive("bend", "wall_thickness", p.wall_thickness);
  require_nonnegative("bend", "flow_rate", p.flow_rate);

  Phantom ph;
  Branch b;
  b.name = "bend";
  const double r = p.radius, w = p.wall_thickness;

  // straight inlet along +x
  const int ni = pieces(p.inlet_length, kStraightSpacing);
  for (int i = 0; i < ni; ++i)
    push(b, Vec3(p.inlet_length * static_cast<double>(i) / ni, 0, 0), r, w);

  // circular arc about (inlet_length, bend_radius, 0), turning toward +y, <= 2 deg per segment
  const int na = pieces(p.bend_angle, 2.0 * kPi / 180.0);
  for (int i = 0; i < na; ++i) {
    const double th = p.bend_angle * static_cast<double>(i) / na;
    push(b,
         Vec3(p.inlet_length + p.bend_radius * std::sin(th), p.bend_radius * (1.0 - std::cos(th)),
              0),
         r, w);
  }

  // straight outlet along the bend's exit direction
  const Vec3 e(p.inlet_length + p.bend_radius * std::sin(p.bend_angle),
               p.bend_radius * (1.0 - std::cos(p.bend_angle)), 0);
  const Vec3 t(std::cos(p.bend_angle), std::sin(p.bend_angle), 0);
  const int no = pieces(p.outlet_length, kStraightSpacing);
  for (int i = 0; i <= no; ++i)
    push(b, e + t * (p.outlet_length * static_cast<double>(i) / no), r, w);

  b.flow_rate = p.flow_rate;
  ph.tree.branches.push_back(std::move(b));
  ph.access = AccessPort{Vec3::Zero(), Vec3::UnitX()};
  ph.description = "paper Fig. 8 bend: " + num(p.inlet_length * 1e3) + " mm inlet, " +
                   num(p.bend_angle * 180.0 / kPi) + " deg bend of centerline radius " +
                   num(p.bend_radius * 1e3) + " mm, " + num(p.outlet_length * 1e3) +
                   " mm outlet, R = " + num(p.radius * 1e3) + " mm";
  validate(ph.tree);
  return ph;
}

}  // namespace af
