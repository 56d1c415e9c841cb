// Surface and centerline readers: STL (hand-written: the format is 20 lines of logic and the
// binary/ASCII detection must be stricter than most libraries are), OBJ (tinyobjloader), CSV.
#include <tiny_obj_loader.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "angioforce/mesh/polydata.hpp"
#include "angioforce/mesh/surface.hpp"

namespace af {
namespace {

std::string fname(const std::filesystem::path& p) { return p.string(); }

std::string read_all(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw MeshError(fname(path) + ": cannot open file: " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw MeshError(fname(path) + ": read error");
  return ss.str();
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
    if (end == tok.c_str() || *end != '\0') fail("expected a number, found \"" + tok + "\"");
    return v;
  };
  auto expect = [&](const char* word) {
    std::string tok;
    if (!next_token(tok)) fail(std::string("file ends before \"") + word + "\" (truncated)");
    if (tok != word) fail(std::string("expected \"") + word + "\", found \"" + tok + "\"");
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
        if (tok != "vertex") fail("expected \"vertex\" or \"endloop\", found \"" + tok + "\"");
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
      fail("unexpected \"" + tok + "\"");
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
  if (!std::filesystem::exists(path)) throw MeshError(fname(path) + ": cannot open file");
  tinyobj::ObjReaderConfig cfg;
  cfg.triangulate = true;
  cfg.vertex_color = false;
  tinyobj::ObjReader reader;
  if (!reader.ParseFromFile(path.string(), cfg)) {
    std::string err = reader.Error();
    while (!err.empty() && (err.back() == '\n' || err.back() == '\r')) err.pop_back();
    std::replace(err.begin(), err.end(), '\n', ' ');
    throw MeshError(fname(path) + ": OBJ: " + (err.empty() ? "parse error" : err));
  }
  const auto& attrib = reader.GetAttrib();
  TriangleMesh m;
  const std::size_t nv = attrib.vertices.size() / 3;
  m.vertices.reserve(nv);
  for (std::size_t i = 0; i < nv; ++i) {
    m.vertices.emplace_back(attrib.vertices[3 * i], attrib.vertices[3 * i + 1],
                            attrib.vertices[3 * i + 2]);
  }
  for (const auto& shape : reader.GetShapes()) {
    const auto& idx = shape.mesh.indices;
    std::size_t off = 0;
    for (const unsigned char fv : shape.mesh.num_face_vertices) {
      if (fv == 3) {
        std::array<int, 3> t{};
        for (int k = 0; k < 3; ++k) {
          const int vi = idx[off + k].vertex_index;
          if (vi < 0 || static_cast<std::size_t>(vi) >= nv) {
            throw MeshError(fname(path) + ": OBJ face refers to vertex " + std::to_string(vi + 1) +
                            " of " + std::to_string(nv));
          }
          t[k] = vi;
        }
        m.triangles.push_back(t);
      }
      off += fv;
    }
  }
  if (m.triangles.empty()) throw MeshError(fname(path) + ": OBJ has no faces");
  check_finite(path, m);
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
        if (r) rad.push_back((*r)[i]);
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
  std::ifstream in(path);
  if (!in) throw MeshError(fname(path) + ": cannot open file: " + std::strerror(errno));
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
      throw MeshError(fname(path) + ":" + std::to_string(line_no) + ": not a number in \"" + row +
                      "\"");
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
