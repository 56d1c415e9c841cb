// Surface and centerline readers: STL (hand-written: the format is 20 lines of logic and the
// binary/ASCII detection must be stricter than most libraries are), OBJ (hand-written: only
// `v` and `f` matter, and tinyobjloader reads "nan" as 0, wraps huge indices, opens `mtllib`
// files and ear-clips polygons in quadratic time), CSV.
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "angioforce/input_limits.hpp"
#include "angioforce/mesh/polydata.hpp"
#include "angioforce/mesh/surface.hpp"

namespace af {
namespace {

std::string fname(const std::filesystem::path& p) { return p.string(); }

std::string read_all(const std::filesystem::path& path) {
  return read_regular_file<MeshError>(path);
}

// a token or line quoted in a message, cut to 60 bytes
std::string q(std::string_view s) {
  std::string out(1, '"');
  out += excerpt(s);
  out += '"';
  return out;
}

std::string lower_ext(const std::filesystem::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

void check_finite(const std::filesystem::path& path, const TriangleMesh& m) {
  for (std::size_t i = 0; i < m.vertices.size(); ++i) {
    if (!all_finite(m.vertices[i])) {
      std::ostringstream os;
      os << fname(path) << ": vertex " << i << " has a non-finite coordinate (" << m.vertices[i].x()
         << ", " << m.vertices[i].y() << ", " << m.vertices[i].z() << ")";
      throw MeshError(os.str());
    }
  }
}

float load_f32(const unsigned char* p) {
  std::uint32_t u = std::uint32_t(p[0]) | (std::uint32_t(p[1]) << 8) | (std::uint32_t(p[2]) << 16) |
                    (std::uint32_t(p[3]) << 24);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

void store_f32(std::string& s, float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  for (int k = 0; k < 4; ++k) s.push_back(char((u >> (8 * k)) & 0xff));
}

// a file is ASCII STL when it starts with "solid" and its first kilobyte is printable text
bool looks_ascii_stl(const std::string& data) {
  std::size_t i = 0;
  while (i < data.size() && std::isspace(static_cast<unsigned char>(data[i]))) ++i;
  if (data.compare(i, 5, "solid") != 0) return false;
  const std::size_t n = std::min<std::size_t>(data.size(), 1024);
  for (std::size_t k = 0; k < n; ++k) {
    const unsigned char c = static_cast<unsigned char>(data[k]);
    if (c == 0 || (c < 32 && !std::isspace(c)) || c > 126) return false;
  }
  return true;
}

TriangleMesh parse_binary_stl(const std::string& data) {
  const auto* b = reinterpret_cast<const unsigned char*>(data.data());
  const std::uint64_t n = std::uint32_t(b[80]) | (std::uint32_t(b[81]) << 8) |
                          (std::uint32_t(b[82]) << 16) | (std::uint32_t(b[83]) << 24);
  TriangleMesh m;
  m.vertices.reserve(3 * n);
  m.triangles.reserve(n);
  for (std::uint64_t t = 0; t < n; ++t) {
    const unsigned char* rec = b + 84 + 50 * t + 12;  // skip the stored normal
    for (int v = 0; v < 3; ++v) {
      m.vertices.emplace_back(load_f32(rec + 12 * v), load_f32(rec + 12 * v + 4),
                              load_f32(rec + 12 * v + 8));
    }
    const int base = static_cast<int>(3 * t);
    m.triangles.push_back({base, base + 1, base + 2});
  }
  return m;
}

TriangleMesh parse_ascii_stl(const std::filesystem::path& path, const std::string& data) {
  TriangleMesh m;
  std::size_t pos = 0;
  int line = 1;
  auto next_token = [&](std::string& tok) {
    while (pos < data.size() && std::isspace(static_cast<unsigned char>(data[pos]))) {
      if (data[pos] == '\n') ++line;
      ++pos;
    }
    const std::size_t start = pos;
    while (pos < data.size() && !std::isspace(static_cast<unsigned char>(data[pos]))) ++pos;
    tok.assign(data, start, pos - start);
    return !tok.empty();
  };
  auto fail = [&](const std::string& what) -> void {
    throw MeshError(fname(path) + ":" + std::to_string(line) + ": ASCII STL: " + what);
  };
  auto number = [&]() {
    std::string tok;
    if (!next_token(tok)) fail("file ends inside a facet (truncated)");
    char* end = nullptr;
    const double v = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0') fail("expected a number, found " + q(tok));
    return v;
  };
  auto expect = [&](const char* word) {
    std::string tok;
    if (!next_token(tok)) fail(std::string("file ends before \"") + word + "\" (truncated)");
    if (tok != word) fail(std::string("expected \"") + word + "\", found " + q(tok));
  };
  std::string tok;
  bool in_solid = false;
  while (next_token(tok)) {
    if (tok == "solid") {
      // the rest of the line is the solid's name
      while (pos < data.size() && data[pos] != '\n') ++pos;
      in_solid = true;
    } else if (tok == "endsolid") {
      while (pos < data.size() && data[pos] != '\n') ++pos;
      in_solid = false;
    } else if (tok == "facet") {
      if (!in_solid) fail("\"facet\" outside \"solid\"");
      expect("normal");
      number();
      number();
      number();
      expect("outer");
      expect("loop");
      std::vector<int> poly;
      for (;;) {
        if (!next_token(tok)) fail("file ends inside a facet (truncated)");
        if (tok == "endloop") break;
        if (tok != "vertex") fail("expected \"vertex\" or \"endloop\", found " + q(tok));
        const double x = number(), y = number(), z = number();
        poly.push_back(static_cast<int>(m.vertices.size()));
        m.vertices.emplace_back(x, y, z);
      }
      expect("endfacet");
      if (poly.size() < 3) fail("facet with fewer than 3 vertices");
      for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
        m.triangles.push_back({poly[0], poly[k], poly[k + 1]});
      }
    } else {
      fail("unexpected " + q(tok));
    }
  }
  if (in_solid) fail("missing \"endsolid\" (truncated)");
  return m;
}

}  // namespace

TriangleMesh read_stl(const std::filesystem::path& path) {
  const std::string data = read_all(path);
  TriangleMesh m;
  bool binary_size_matches = false;
  std::uint64_t n_declared = 0;
  if (data.size() >= 84) {
    const auto* b = reinterpret_cast<const unsigned char*>(data.data());
    n_declared = std::uint32_t(b[80]) | (std::uint32_t(b[81]) << 8) | (std::uint32_t(b[82]) << 16) |
                 (std::uint32_t(b[83]) << 24);
    binary_size_matches = (84 + 50 * n_declared == data.size());
  }
  if (binary_size_matches) {
    m = parse_binary_stl(data);
  } else if (looks_ascii_stl(data)) {
    m = parse_ascii_stl(path, data);
  } else if (data.size() < 84) {
    throw MeshError(fname(path) + ": not an ASCII STL and too short for a binary STL (" +
                    std::to_string(data.size()) + " bytes < 84-byte header)");
  } else {
    const std::uint64_t expected = 84 + 50 * n_declared;
    throw MeshError(fname(path) + ": binary STL says " + std::to_string(n_declared) +
                    " triangles (84 + 50*" + std::to_string(n_declared) + " = " +
                    std::to_string(expected) + " bytes) but the file has " +
                    std::to_string(data.size()) + " bytes" +
                    (data.size() < expected ? " (truncated)" : " (triangle count does not match)"));
  }
  if (m.triangles.empty()) throw MeshError(fname(path) + ": STL has no triangles");
  check_finite(path, m);
  return m;
}

TriangleMesh read_obj(const std::filesystem::path& path) {
  const std::string data = read_all(path);
  TriangleMesh m;
  struct Face {
    std::size_t line;
    std::size_t first;  // into `refs`
    std::size_t count;
  };
  std::vector<Face> faces;
  std::vector<long long> refs;  // 0-based vertex indices, resolved
  std::size_t line_no = 0;
  auto fail = [&](const std::string& what) -> void {
    throw MeshError(fname(path) + ":" + std::to_string(line_no) + ": OBJ: " + what);
  };
  auto is_blank = [](char ch) { return ch == ' ' || ch == '\t' || ch == '\r'; };
  std::size_t pos = 0;
  while (pos < data.size()) {
    ++line_no;
    std::size_t eol = data.find('\n', pos);
    if (eol == std::string::npos) eol = data.size();
    const std::string_view line(data.data() + pos, eol - pos);
    pos = eol + 1;
    // tokens of the line, up to a comment
    std::size_t i = 0;
    auto next = [&]() -> std::string_view {
      while (i < line.size() && is_blank(line[i])) ++i;
      if (i >= line.size() || line[i] == '#') return {};
      const std::size_t start = i;
      while (i < line.size() && !is_blank(line[i]) && line[i] != '#') ++i;
      return line.substr(start, i - start);
    };
    const std::string_view key = next();
    if (key == "v") {
      double xyz[3];
      for (double& c : xyz) {
        std::string_view tok = next();
        if (tok.size() > 1 && tok.front() == '+') tok.remove_prefix(1);
        if (tok.empty()) fail("vertex needs 3 coordinates (v x y z)");
        const auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), c);
        if (ptr != tok.data() + tok.size() ||
            (ec != std::errc() && ec != std::errc::result_out_of_range)) {
          fail("expected a number, found " + q(tok));
        }
        if (ec == std::errc::result_out_of_range || !std::isfinite(c)) {
          fail("vertex " + std::to_string(m.vertices.size() + 1) + " has a non-finite coordinate " +
               q(tok));
        }
      }
      m.vertices.emplace_back(xyz[0], xyz[1], xyz[2]);
    } else if (key == "f") {
      Face f{line_no, refs.size(), 0};
      for (std::string_view tok = next(); !tok.empty(); tok = next()) {
        // v, v/vt, v//vn or v/vt/vn: only v matters
        const std::string_view v = tok.substr(0, tok.find('/'));
        long long idx = 0;
        const auto [ptr, ec] = std::from_chars(v.data(), v.data() + v.size(), idx);
        if (ptr != v.data() + v.size() || v.empty() ||
            (ec != std::errc() && ec != std::errc::result_out_of_range)) {
          fail("expected a vertex index, found " + q(tok));
        }
        // negative indices count back from the last vertex read so far
        const long long n_read = static_cast<long long>(m.vertices.size());
        if (ec == std::errc::result_out_of_range || idx == 0 || (idx < 0 && -idx > n_read)) {
          fail("face refers to vertex " + excerpt(v) + " of " + std::to_string(n_read) +
               " read so far");
        }
        refs.push_back(idx > 0 ? idx - 1 : n_read + idx);
        ++f.count;
      }
      if (f.count < 3) fail("face with fewer than 3 vertices");
      faces.push_back(f);
    }
    // every other statement (vt, vn, g, o, s, usemtl, mtllib, l, ...) is not needed: materials
    // are never opened
  }
  const long long nv = static_cast<long long>(m.vertices.size());
  if (nv > std::numeric_limits<int>::max()) {
    throw MeshError(fname(path) + ": OBJ has more vertices than the reader can index");
  }
  for (const Face& f : faces) {
    for (std::size_t k = 0; k < f.count; ++k) {
      if (refs[f.first + k] >= nv) {
        line_no = f.line;
        fail("face refers to vertex " + std::to_string(refs[f.first + k] + 1) + " of " +
             std::to_string(nv));
      }
    }
    // fan from the first vertex: linear time, exact for the convex polygons exporters write
    for (std::size_t k = 1; k + 1 < f.count; ++k) {
      m.triangles.push_back({static_cast<int>(refs[f.first]), static_cast<int>(refs[f.first + k]),
                             static_cast<int>(refs[f.first + k + 1])});
    }
  }
  if (m.triangles.empty()) throw MeshError(fname(path) + ": OBJ has no faces");
  return m;
}

TriangleMesh read_vtp_surface(const std::filesystem::path& path) {
  PolyData pd = read_vtp(path);
  TriangleMesh m;
  m.vertices = std::move(pd.points);
  for (const auto& poly : pd.polys) {
    for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
      m.triangles.push_back({poly[0], poly[k], poly[k + 1]});
    }
  }
  if (m.triangles.empty()) throw MeshError(fname(path) + ": .vtp has no polygons (Polys)");
  return m;
}

TriangleMesh read_surface(const std::filesystem::path& path) {
  const std::string e = lower_ext(path);
  if (e == ".stl") return read_stl(path);
  if (e == ".obj") return read_obj(path);
  if (e == ".vtp") return read_vtp_surface(path);
  throw MeshError(fname(path) + ": unknown surface format \"" + e +
                  "\" (expected .stl, .obj or .vtp)");
}

void write_stl_binary(const std::filesystem::path& path, const TriangleMesh& mesh,
                      const std::string& header) {
  std::string out(80, ' ');
  std::copy_n(header.begin(), std::min<std::size_t>(header.size(), 80), out.begin());
  const auto n = static_cast<std::uint32_t>(mesh.triangles.size());
  for (int k = 0; k < 4; ++k) out.push_back(char((n >> (8 * k)) & 0xff));
  for (const auto& t : mesh.triangles) {
    const Vec3& a = mesh.vertices[t[0]];
    const Vec3& b = mesh.vertices[t[1]];
    const Vec3& c = mesh.vertices[t[2]];
    Vec3 nrm = (b - a).cross(c - a);
    if (nrm.norm() > 0) nrm.normalize();
    for (int k = 0; k < 3; ++k) store_f32(out, static_cast<float>(nrm[k]));
    for (const Vec3* v : {&a, &b, &c}) {
      for (int k = 0; k < 3; ++k) store_f32(out, static_cast<float>((*v)[k]));
    }
    out.push_back(0);
    out.push_back(0);
  }
  std::ofstream f(path, std::ios::binary);
  f.write(out.data(), static_cast<std::streamsize>(out.size()));
  if (!f) throw MeshError(fname(path) + ": write failed");
}

void write_stl_ascii(const std::filesystem::path& path, const TriangleMesh& mesh) {
  std::ofstream f(path);
  f.precision(9);
  f << "solid angioforce\n";
  for (const auto& t : mesh.triangles) {
    const Vec3& a = mesh.vertices[t[0]];
    const Vec3& b = mesh.vertices[t[1]];
    const Vec3& c = mesh.vertices[t[2]];
    Vec3 nrm = (b - a).cross(c - a);
    if (nrm.norm() > 0) nrm.normalize();
    f << "  facet normal " << nrm.x() << ' ' << nrm.y() << ' ' << nrm.z() << "\n    outer loop\n";
    for (const Vec3* v : {&a, &b, &c}) {
      f << "      vertex " << v->x() << ' ' << v->y() << ' ' << v->z() << '\n';
    }
    f << "    endloop\n  endfacet\n";
  }
  f << "endsolid angioforce\n";
  if (!f) throw MeshError(fname(path) + ": write failed");
}

Polylines read_centerline(const std::filesystem::path& path) {
  const std::string e = lower_ext(path);
  Polylines out;
  if (e == ".vtp") {
    const PolyData pd = read_vtp(path);
    const std::vector<double>* r = nullptr;
    for (const char* name : {"MaximumInscribedSphereRadius", "Radius", "radius"}) {
      auto it = pd.point_data.find(name);
      if (it != pd.point_data.end()) {
        r = &it->second;
        break;
      }
    }
    for (const auto& line : pd.lines) {
      if (line.size() < 2) continue;
      std::vector<Vec3> pts;
      std::vector<double> rad;
      for (int i : line) {
        pts.push_back(pd.points[i]);
        if (r) {
          if (!std::isfinite((*r)[i])) {
            throw MeshError(fname(path) + ": point " + std::to_string(i) +
                            " has a non-finite radius");
          }
          rad.push_back((*r)[i]);
        }
      }
      out.lines.push_back(std::move(pts));
      if (r) out.radius.push_back(std::move(rad));
    }
    if (out.lines.empty()) throw MeshError(fname(path) + ": .vtp has no polylines (Lines)");
    return out;
  }
  if (e != ".csv") {
    throw MeshError(fname(path) + ": unknown centerline format \"" + e +
                    "\" (expected .vtp or .csv)");
  }
  // csv: x,y,z,radius[,line]; a first row that does not parse as numbers is a header
  std::istringstream in(read_all(path));
  std::string row;
  int line_no = 0;
  long current_id = 0;
  bool have_line = false;
  while (std::getline(in, row)) {
    ++line_no;
    if (!row.empty() && row.back() == '\r') row.pop_back();
    if (row.find_first_not_of(" \t") == std::string::npos || row[0] == '#') continue;
    std::vector<double> vals;
    std::stringstream ss(row);
    std::string cell;
    bool numeric = true;
    while (std::getline(ss, cell, ',')) {
      const char* s = cell.c_str();
      char* end = nullptr;
      const double v = std::strtod(s, &end);
      while (end && *end && std::isspace(static_cast<unsigned char>(*end))) ++end;
      if (end == s || (end && *end != '\0')) {
        numeric = false;
        break;
      }
      vals.push_back(v);
    }
    if (!numeric) {
      if (!have_line && out.lines.empty()) continue;  // header
      throw MeshError(fname(path) + ":" + std::to_string(line_no) + ": not a number in " + q(row));
    }
    if (vals.size() != 4 && vals.size() != 5) {
      throw MeshError(fname(path) + ":" + std::to_string(line_no) + ": expected 4 or 5 columns " +
                      "(x,y,z,radius[,line]), found " + std::to_string(vals.size()));
    }
    for (double v : vals) {
      if (!std::isfinite(v)) {
        throw MeshError(fname(path) + ":" + std::to_string(line_no) + ": non-finite value");
      }
    }
    if (vals[3] <= 0) {
      throw MeshError(fname(path) + ":" + std::to_string(line_no) + ": radius " +
                      std::to_string(vals[3]) + " must be > 0");
    }
    const long id = vals.size() == 5 ? std::lround(vals[4]) : 0;
    if (!have_line || id != current_id) {
      out.lines.emplace_back();
      out.radius.emplace_back();
      current_id = id;
      have_line = true;
    }
    out.lines.back().emplace_back(vals[0], vals[1], vals[2]);
    out.radius.back().push_back(vals[3]);
  }
  for (std::size_t k = 0; k < out.lines.size(); ++k) {
    if (out.lines[k].size() < 2) {
      throw MeshError(fname(path) + ": centerline line " + std::to_string(k) +
                      " has fewer than 2 points");
    }
  }
  if (out.lines.empty()) throw MeshError(fname(path) + ": no centerline points");
  return out;
}

}  // namespace af
