// Readers and surface clean-up: round trips of files made here, the shared CT data with the
// counts of its README, and bad input that must fail with the file and the problem named.
// Compiled twice: into mesh_readers_test and, with ASan/UBSan, into mesh_readers_asan_test.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <zlib.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

#include "angioforce/input_limits.hpp"
#include "angioforce/mesh/polydata.hpp"
#include "angioforce/mesh/surface.hpp"

namespace af {
namespace {

namespace fs = std::filesystem;

fs::path tmp_dir() {
  const fs::path d = fs::path(AF_BINARY_DIR) / "tests-mesh-tmp" /
                     ::testing::UnitTest::GetInstance()->current_test_info()->name();
  fs::create_directories(d);
  return d;
}

std::string shared(const std::string& rel) { return std::string(AF_DATA_DIR) + "/vessels/" + rel; }

// an open tube along z: n_around x n_along quads split into triangles, wound so that normals
// point into the tube (the shared data's convention) unless `outward`
TriangleMesh tube(double radius, double length, int n_around, int n_along, bool outward = false) {
  TriangleMesh m;
  for (int j = 0; j <= n_along; ++j) {
    for (int i = 0; i < n_around; ++i) {
      const double a = 2 * kPi * i / n_around;
      m.vertices.emplace_back(radius * std::cos(a), radius * std::sin(a), length * j / n_along);
    }
  }
  auto id = [&](int i, int j) { return j * n_around + (i % n_around); };
  for (int j = 0; j < n_along; ++j) {
    for (int i = 0; i < n_around; ++i) {
      // counter-clockwise seen from outside = outward normal
      std::array<int, 3> t1{id(i, j), id(i + 1, j), id(i + 1, j + 1)};
      std::array<int, 3> t2{id(i, j), id(i + 1, j + 1), id(i, j + 1)};
      if (!outward) {
        std::swap(t1[1], t1[2]);
        std::swap(t2[1], t2[2]);
      }
      m.triangles.push_back(t1);
      m.triangles.push_back(t2);
    }
  }
  return m;
}

void write_file(const fs::path& p, const std::string& s) {
  std::ofstream f(p, std::ios::binary);
  f.write(s.data(), static_cast<std::streamsize>(s.size()));
}

std::string read_file(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const MeshError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Stl, BinaryRoundTripKeepsEveryTriangle) {
  const TriangleMesh m = tube(4.0, 20.0, 12, 5);
  const fs::path p = tmp_dir() / "tube.stl";
  write_stl_binary(p, m);
  EXPECT_EQ(fs::file_size(p), 84u + 50u * m.triangles.size());
  const TriangleMesh r = read_stl(p);
  ASSERT_EQ(r.triangles.size(), m.triangles.size());
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const Vec3 a = m.vertices[m.triangles[t][k]], b = r.vertices[r.triangles[t][k]];
      EXPECT_LT((a - b).norm(), 1e-5) << "triangle " << t;  // float32 storage
    }
  }
}

TEST(Stl, BinaryWhoseHeaderStartsWithSolidIsReadAsBinary) {
  const TriangleMesh m = tube(4.0, 20.0, 8, 2);
  const fs::path p = tmp_dir() / "solid-header.stl";
  write_stl_binary(p, m, "solid looks like ascii but is binary");
  EXPECT_EQ(read_stl(p).triangles.size(), m.triangles.size());
}

TEST(Stl, AsciiRoundTripKeepsEveryTriangle) {
  const TriangleMesh m = tube(4.0, 20.0, 10, 3);
  const fs::path p = tmp_dir() / "tube-ascii.stl";
  write_stl_ascii(p, m);
  const TriangleMesh r = read_stl(p);
  ASSERT_EQ(r.triangles.size(), m.triangles.size());
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_LT((m.vertices[m.triangles[t][k]] - r.vertices[r.triangles[t][k]]).norm(), 1e-7);
    }
  }
}

TEST(Obj, QuadsAreTriangulated) {
  const fs::path p = tmp_dir() / "quad.obj";
  write_file(p,
             "# two quads\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\n"
             "f 1 2 3 4\nf 1 2 6 5\n");
  const TriangleMesh r = read_obj(p);
  ASSERT_EQ(r.vertices.size(), 6u);
  ASSERT_EQ(r.triangles.size(), 4u);
  EXPECT_EQ(r.vertices[2], Vec3(1, 1, 0));
}

TEST(Obj, RoundTripOfATubeThroughPrepare) {
  const TriangleMesh m = tube(4e-3, 20e-3, 12, 4);
  const fs::path p = tmp_dir() / "tube.obj";
  std::ofstream f(p);
  f.precision(17);
  for (const Vec3& v : m.vertices) f << "v " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
  for (const auto& t : m.triangles)
    f << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
  f.close();
  const PreparedSurface ps = prepare_surface(read_obj(p), {}, p.string());
  EXPECT_EQ(ps.report.n_vertices, static_cast<int>(m.vertices.size()));
  EXPECT_EQ(ps.report.n_triangles, static_cast<int>(m.triangles.size()));
  EXPECT_EQ(ps.open_ends.size(), 2u);
}

PolyData sample_polydata() {
  PolyData pd;
  for (int i = 0; i < 7; ++i) pd.points.emplace_back(0.1 * i, std::sin(i), 1e3 + i / 3.0);
  pd.polys = {{0, 1, 2}, {2, 3, 4, 5}};
  pd.lines = {{0, 1, 2, 3}, {3, 4, 5, 6}};
  pd.point_data["MaximumInscribedSphereRadius"] = {1.5, 2.25, 3.125, 4.0, 5.5, 6.0, 7.75};
  return pd;
}

TEST(Vtp, RoundTripInEveryEncoding) {
  using F = VtpWriteOptions::Format;
  const PolyData pd = sample_polydata();
  int n = 0;
  for (F format : {F::kAscii, F::kBinaryInline, F::kAppendedRaw, F::kAppendedBase64}) {
    for (bool compress : {false, true}) {
      for (bool h64 : {false, true}) {
        if (format == F::kAscii && (compress || h64)) continue;
        VtpWriteOptions opt;
        opt.format = format;
        opt.compress = compress;
        opt.header_uint64 = h64;
        opt.block_size = 40;  // several zlib blocks, the last one partial
        const fs::path p = tmp_dir() / ("pd-" + std::to_string(n++) + ".vtp");
        write_vtp(p, pd, opt);
        const PolyData r = read_vtp(p);
        SCOPED_TRACE(p.string());
        ASSERT_EQ(r.points.size(), pd.points.size());
        for (std::size_t i = 0; i < pd.points.size(); ++i) EXPECT_EQ(r.points[i], pd.points[i]);
        EXPECT_EQ(r.polys, pd.polys);
        EXPECT_EQ(r.lines, pd.lines);
        EXPECT_EQ(r.point_data.at("MaximumInscribedSphereRadius"),
                  pd.point_data.at("MaximumInscribedSphereRadius"));
      }
    }
  }
  EXPECT_EQ(n, 13);
}

TEST(Vtp, CenterlineFromVtpCarriesItsRadius) {
  const fs::path p = tmp_dir() / "cl.vtp";
  write_vtp(p, sample_polydata(), {});
  const Polylines pl = read_centerline(p);
  ASSERT_EQ(pl.lines.size(), 2u);
  ASSERT_EQ(pl.radius.size(), 2u);
  EXPECT_EQ(pl.radius[1].back(), 7.75);
}

TEST(Csv, CenterlineWithHeaderAndLineIds) {
  const fs::path p = tmp_dir() / "cl.csv";
  write_file(p, "x,y,z,radius,line\n0,0,0,4,0\n0,0,1,4,0\n0,0,1,3,1\n1,0,2,3,1\n1,0,3,2.5,1\n");
  const Polylines pl = read_centerline(p);
  ASSERT_EQ(pl.lines.size(), 2u);
  EXPECT_EQ(pl.lines[1].size(), 3u);
  EXPECT_EQ(pl.radius[1][2], 2.5);
}

TEST(Csv, BadRowsNameFileAndLine) {
  const fs::path p = tmp_dir() / "bad.csv";
  write_file(p, "x,y,z,radius\n0,0,0,4\n0,0,abc,4\n");
  const std::string e = error_of([&] { read_centerline(p); });
  EXPECT_NE(e.find("bad.csv:3"), std::string::npos) << e;
  write_file(p, "0,0,0,4\n0,0,1,-1\n");
  const std::string e2 = error_of([&] { read_centerline(p); });
  EXPECT_NE(e2.find("bad.csv:2"), std::string::npos) << e2;
  EXPECT_NE(e2.find("must be > 0"), std::string::npos) << e2;
}

// ---- clean-up ----

TEST(Prepare, TubeHasTwoOpenEndsWithOutwardNormalsAndItsRadius) {
  const double r = 4e-3, l = 30e-3;
  const PreparedSurface ps = prepare_surface(tube(r, l, 32, 10), {}, "tube");
  ASSERT_EQ(ps.open_ends.size(), 2u);
  for (const OpenEnd& e : ps.open_ends) {
    EXPECT_NEAR(e.radius, r, 1e-12);
    const double z_expected = e.center.z() < 0.5 * l ? 0.0 : l;
    EXPECT_NEAR(e.center.z(), z_expected, 1e-12);
    // outward: -z at z = 0, +z at z = l
    EXPECT_NEAR(e.normal.z(), z_expected == 0.0 ? -1.0 : 1.0, 1e-9);
  }
  EXPECT_FALSE(ps.report.flipped_to_inward);
  EXPECT_LT(ps.report.signed_volume, 0.0);
  // volume of the capped 32-gon prism
  const double v = 0.5 * 32 * r * r * std::sin(2 * kPi / 32) * l;
  EXPECT_NEAR(ps.report.signed_volume, -v, 1e-12);
}

TEST(Prepare, OutwardWindingIsReversedToPointIntoTheLumen) {
  const PreparedSurface ps = prepare_surface(tube(4e-3, 30e-3, 16, 4, true), {}, "tube");
  EXPECT_TRUE(ps.report.flipped_to_inward);
  EXPECT_LT(ps.report.signed_volume, 0.0);
  // a triangle's normal now points towards the axis
  const auto& t = ps.mesh.triangles[0];
  const Vec3 a = ps.mesh.vertices[t[0]], b = ps.mesh.vertices[t[1]], c = ps.mesh.vertices[t[2]];
  const Vec3 n = (b - a).cross(c - a);
  const Vec3 centroid = (a + b + c) / 3.0;
  EXPECT_LT(n.dot(Vec3(centroid.x(), centroid.y(), 0.0)), 0.0);
}

TEST(Prepare, InconsistentTrianglesAreReoriented) {
  TriangleMesh m = tube(4e-3, 30e-3, 16, 4);
  for (std::size_t t = 5; t < m.triangles.size(); t += 7)
    std::swap(m.triangles[t][1], m.triangles[t][2]);
  const PreparedSurface ps = prepare_surface(m, {}, "tube");
  EXPECT_GT(ps.report.n_flipped_for_consistency, 0);
  EXPECT_LT(ps.report.signed_volume, 0.0);
  EXPECT_EQ(ps.open_ends.size(), 2u);
}

TEST(Prepare, WeldMergesCloseVerticesAndDropsCollapsedTriangles) {
  TriangleMesh m = tube(4e-3, 30e-3, 16, 4);
  // split into a triangle soup, jitter copies by less than the tolerance
  TriangleMesh soup;
  int k = 0;
  for (const auto& t : m.triangles) {
    std::array<int, 3> nt{};
    for (int c = 0; c < 3; ++c) {
      nt[c] = static_cast<int>(soup.vertices.size());
      soup.vertices.push_back(m.vertices[t[c]] + Vec3::Constant(((k++ % 3) - 1) * 1e-8));
    }
    soup.triangles.push_back(nt);
  }
  // a sliver whose two vertices lie within the tolerance: collapses to a repeated vertex
  soup.vertices.push_back(m.vertices[0]);
  soup.vertices.push_back(m.vertices[0] + Vec3(0, 0, 2e-8));
  soup.vertices.push_back(m.vertices[1]);
  const int n = static_cast<int>(soup.vertices.size());
  soup.triangles.push_back({n - 3, n - 2, n - 1});
  SurfaceOptions opt;
  opt.weld_tolerance = 1e-7;
  const PreparedSurface ps = prepare_surface(soup, opt, "soup");
  EXPECT_EQ(ps.report.n_vertices, static_cast<int>(m.vertices.size()));
  EXPECT_EQ(ps.report.n_triangles, static_cast<int>(m.triangles.size()));
  EXPECT_EQ(ps.report.n_degenerate, 1);
  EXPECT_EQ(ps.report.n_non_manifold_edges, 0);
}

TEST(Prepare, NonManifoldEdgeAndSmallHoleAreReported) {
  TriangleMesh m = tube(4e-3, 30e-3, 48, 24);
  // a fin: one more triangle on an interior edge of the wall
  const auto t0 = m.triangles[40];
  m.vertices.emplace_back(0.0, 0.0, 15e-3);
  m.triangles.push_back({t0[0], t0[1], static_cast<int>(m.vertices.size()) - 1});
  // a hole: drop one triangle away from the ends
  m.triangles.erase(m.triangles.begin() + 1000);
  const PreparedSurface ps = prepare_surface(m, {}, "tube");
  EXPECT_EQ(ps.report.n_non_manifold_edges, 1);
  EXPECT_EQ(ps.open_ends.size(), 2u);
  EXPECT_EQ(ps.report.holes.size(), 1u);
  bool warned = false;
  for (const auto& w : ps.report.warnings) warned |= w.find("non-manifold") != std::string::npos;
  EXPECT_TRUE(warned);
}

// ---- the shared CT data (counts from data/vessels/README.md) ----

TEST(SharedData, AbdominalAortaLoadsWithTheReadmeCounts) {
  TriangleMesh m = read_surface(shared("abdominal-aorta-vmtk/aorta-surface-open-ends.stl"));
  EXPECT_EQ(m.triangles.size(), 11887u);
  scale_mesh(m, 1e-3);
  const PreparedSurface ps = prepare_surface(m, {}, "aorta");
  EXPECT_EQ(ps.report.n_vertices, 6068);
  EXPECT_EQ(ps.report.n_triangles, 11887);
  EXPECT_EQ(ps.report.n_non_manifold_edges, 0);
  EXPECT_FALSE(ps.report.flipped_to_inward);  // README: normals already point into the lumen
  ASSERT_EQ(ps.open_ends.size(), 3u);
  EXPECT_NEAR(ps.open_ends[0].radius, 7.7e-3, 0.1e-3);  // aortic inlet
  EXPECT_NEAR(ps.open_ends[1].radius, 4.4e-3, 0.1e-3);  // iliacs
  EXPECT_NEAR(ps.open_ends[2].radius, 4.4e-3, 0.1e-3);
}

TEST(SharedData, CappedAortaIsWatertight) {
  TriangleMesh m = read_surface(shared("abdominal-aorta-vmtk/aorta-surface.stl"));
  EXPECT_EQ(m.triangles.size(), 12932u);
  scale_mesh(m, 1e-3);
  const PreparedSurface ps = prepare_surface(m, {}, "aorta");
  EXPECT_EQ(ps.report.n_boundary_edges, 0);
  EXPECT_TRUE(ps.open_ends.empty());
  // README bounding box (mm): x 205.6-239.9, y 97.7-181.6, z 12.5-35.4
  const Vec3 lo(205.6e-3, 97.7e-3, 12.5e-3), hi(239.9e-3, 181.6e-3, 35.4e-3);
  EXPECT_LT((ps.report.lo - lo).cwiseAbs().maxCoeff(), 0.06e-3);
  EXPECT_LT((ps.report.hi - hi).cwiseAbs().maxCoeff(), 0.06e-3);
}

TEST(SharedData, CarotidLoadsWithTheReadmeCounts) {
  TriangleMesh m = read_surface(shared("carotid-bifurcation/carotids.stl"));
  scale_mesh(m, 1e-3);
  const PreparedSurface ps = prepare_surface(m, {}, "carotid");
  EXPECT_EQ(ps.report.n_vertices, 1164);
  EXPECT_EQ(ps.report.n_triangles, 2289);
  ASSERT_EQ(ps.open_ends.size(), 3u);
  EXPECT_NEAR(ps.open_ends[0].radius, 4.6e-3, 0.1e-3);
  EXPECT_NEAR(ps.open_ends[1].radius, 3.5e-3, 0.1e-3);
  EXPECT_NEAR(ps.open_ends[2].radius, 3.1e-3, 0.1e-3);
}

TEST(SharedData, VmtkCenterlineHas409PointsTwoLinesAndItsRadiusRange) {
  const fs::path p = shared("abdominal-aorta-vmtk/aorta-centerline.vtp");
  const PolyData pd = read_vtp(p);
  EXPECT_EQ(pd.points.size(), 409u);
  EXPECT_EQ(pd.lines.size(), 2u);
  const auto& r = pd.point_data.at("MaximumInscribedSphereRadius");
  EXPECT_NEAR(*std::min_element(r.begin(), r.end()), 2.78, 0.005);
  EXPECT_NEAR(*std::max_element(r.begin(), r.end()), 7.58, 0.005);
  const Polylines pl = read_centerline(p);
  std::vector<double> len;
  for (const auto& l : pl.lines) {
    double s = 0;
    for (std::size_t i = 1; i < l.size(); ++i) s += (l[i] - l[i - 1]).norm();
    len.push_back(s);
  }
  EXPECT_NEAR(len[0], 77.8, 0.05);
  EXPECT_NEAR(len[1], 76.2, 0.05);
  // the branch file: the same lines split into 6 segments (GroupIds are cell data)
  const PolyData br = read_vtp(shared("abdominal-aorta-vmtk/aorta-centerline-branches.vtp"));
  EXPECT_EQ(br.lines.size(), 6u);
  EXPECT_EQ(br.point_data.count("MaximumInscribedSphereRadius"), 1u);
}

// ---- bad input: one clear line naming the file and the problem ----

TEST(BadInput, TruncatedBinaryStl) {
  const fs::path p = tmp_dir() / "truncated.stl";
  const std::string full = read_file(shared("carotid-bifurcation/carotids.stl"));
  write_file(p, full.substr(0, full.size() - 1000));
  const std::string e = error_of([&] { read_stl(p); });
  EXPECT_NE(e.find("truncated.stl"), std::string::npos) << e;
  EXPECT_NE(e.find("2289 triangles"), std::string::npos) << e;
  EXPECT_NE(e.find("truncated"), std::string::npos) << e;
  write_file(p, full.substr(0, 50));
  const std::string e2 = error_of([&] { read_stl(p); });
  EXPECT_NE(e2.find("too short"), std::string::npos) << e2;
}

TEST(BadInput, StlTriangleCountDoesNotMatchSize) {
  const fs::path p = tmp_dir() / "count.stl";
  std::string full = read_file(shared("carotid-bifurcation/carotids.stl"));
  full[80] = 0x10;  // count 2289 -> another number, size unchanged
  write_file(p, full);
  const std::string e = error_of([&] { read_stl(p); });
  EXPECT_NE(e.find("count.stl"), std::string::npos) << e;
  EXPECT_NE(e.find("does not match"), std::string::npos) << e;
}

TEST(BadInput, VtpWithCorruptZlibBlock) {
  const fs::path p = tmp_dir() / "corrupt.vtp";
  VtpWriteOptions opt;
  opt.format = VtpWriteOptions::Format::kAppendedRaw;
  opt.compress = true;
  write_vtp(p, sample_polydata(), opt);
  std::string s = read_file(p);
  // flip bytes inside the first compressed block (after '_' and its header)
  const std::size_t us = s.find('_', s.find("<AppendedData"));
  for (std::size_t i = us + 1 + 16 + 2; i < us + 1 + 16 + 10; ++i) s[i] = static_cast<char>(~s[i]);
  write_file(p, s);
  const std::string e = error_of([&] { read_vtp(p); });
  EXPECT_NE(e.find("corrupt.vtp"), std::string::npos) << e;
  EXPECT_NE(e.find("corrupt zlib block"), std::string::npos) << e;
}

TEST(BadInput, VtpTruncatedAndMalformed) {
  const fs::path p = tmp_dir() / "cut.vtp";
  write_vtp(p, sample_polydata(), {});
  const std::string s = read_file(p);
  write_file(p, s.substr(0, s.size() / 2));
  EXPECT_NE(error_of([&] { read_vtp(p); }).find("cut.vtp"), std::string::npos);
  write_file(p, "<VTKFile type=\"UnstructuredGrid\"></VTKFile>");
  EXPECT_NE(error_of([&] { read_vtp(p); }).find("expected \"PolyData\""), std::string::npos);
  write_file(p, "not xml at all");
  EXPECT_NE(error_of([&] { read_vtp(p); }).find("cut.vtp"), std::string::npos);
}

TEST(BadInput, MeshWithNaNCoordinates) {
  TriangleMesh m = tube(4.0, 20.0, 8, 2);
  m.vertices[5].y() = std::numeric_limits<double>::quiet_NaN();
  const fs::path p = tmp_dir() / "nan.stl";
  write_stl_binary(p, m);
  const std::string e = error_of([&] { read_stl(p); });
  EXPECT_NE(e.find("nan.stl"), std::string::npos) << e;
  EXPECT_NE(e.find("non-finite"), std::string::npos) << e;
  const fs::path q = tmp_dir() / "nan-ascii.stl";
  write_file(q,
             "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex nan 0 0\n"
             "vertex 0 1 0\nendloop\nendfacet\nendsolid x\n");
  EXPECT_NE(error_of([&] { read_stl(q); }).find("non-finite"), std::string::npos);
}

TEST(BadInput, AsciiStlErrorsNameTheLine) {
  const fs::path p = tmp_dir() / "bad-ascii.stl";
  write_file(p, "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 zero 0\n");
  const std::string e = error_of([&] { read_stl(p); });
  EXPECT_NE(e.find("bad-ascii.stl:5"), std::string::npos) << e;
}

TEST(BadInput, MissingFileAndUnknownFormat) {
  EXPECT_NE(error_of([&] { read_surface("/nonexistent/x.stl"); }).find("cannot open"),
            std::string::npos);
  EXPECT_NE(error_of([&] { read_surface("x.ply"); }).find("unknown surface format"),
            std::string::npos);
}

// --- hostile input: sizes that overflow, zlib bombs, special files, non-finite OBJ values ---

// a minimal VTP with `np` declared points and the Points array given as `array_xml`
std::string vtp_with(const std::string& piece_attrs, const std::string& points_xml,
                     const std::string& extra = "", const std::string& file_attrs = "") {
  return "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" "
         "byte_order=\"LittleEndian\"" +
         file_attrs + ">\n<PolyData>\n<Piece " + piece_attrs + ">\n<Points>" + points_xml +
         "</Points>\n" + extra + "</Piece>\n</PolyData>\n</VTKFile>\n";
}

TEST(BadInput, VtpHugePointCountsAreRejectedInEveryEncoding) {
  // 6148914691236517206 * 3 wraps to 2 in 64-bit size arithmetic; 768614336404564651 * 24
  // bytes wraps to 8
  const fs::path p = tmp_dir() / "huge.vtp";
  for (const char* np : {"6148914691236517206", "768614336404564651", "3074457345618258603",
                         "9223372036854775807", "2147483648"}) {
    SCOPED_TRACE(np);
    write_file(p, vtp_with(std::string("NumberOfPoints=\"") + np + "\"",
                           "<DataArray type=\"Float64\" NumberOfComponents=\"3\" "
                           "format=\"ascii\">0 0 0 1 1 1</DataArray>"));
    const std::string e = error_of([&] { read_vtp(p); });
    EXPECT_NE(e.find("huge.vtp: Piece declares"), std::string::npos) << e;
  }
  // the same counts on the cells, in ascii, inline binary and appended (raw and base64) data
  using F = VtpWriteOptions::Format;
  for (F format : {F::kAscii, F::kBinaryInline, F::kAppendedRaw, F::kAppendedBase64}) {
    for (bool compress : {false, true}) {
      if (format == F::kAscii && compress) continue;
      VtpWriteOptions opt;
      opt.format = format;
      opt.compress = compress;
      write_vtp(p, sample_polydata(), opt);
      const std::string good = read_file(p);
      for (const char* n : {"6148914691236517206", "768614336404564651", "2305843009213693952"}) {
        for (const char* attr : {"NumberOfPolys=\"2\"", "NumberOfLines=\"2\""}) {
          std::string s = good;
          const std::size_t at = s.find(attr);
          ASSERT_NE(at, std::string::npos);
          const std::string key(attr, std::strchr(attr, '=') - attr);
          s.replace(at, std::strlen(attr), key + "=\"" + n + "\"");
          write_file(p, s);
          SCOPED_TRACE(std::string(n) + " " + key + " format " +
                       std::to_string(static_cast<int>(format)) + (compress ? " zlib" : ""));
          const std::string e = error_of([&] { read_vtp(p); });
          EXPECT_EQ(e.rfind(p.string() + ": ", 0), 0u) << e;
          EXPECT_TRUE(e.find("expected") != std::string::npos ||
                      e.find("more than") != std::string::npos ||
                      e.find("overflow") != std::string::npos)
              << e;
        }
      }
    }
  }
}

TEST(BadInput, VtpOffsetsAndConnectivityMustBeIntegersInRange) {
  const std::string pts =
      "<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">0 0 0 1 0 0 0 1 "
      "0</DataArray>";
  const fs::path p = tmp_dir() / "cells.vtp";
  auto polys = [](const std::string& conn, const std::string& offs) {
    return "<Polys><DataArray type=\"Float64\" Name=\"connectivity\" format=\"ascii\">" + conn +
           "</DataArray><DataArray type=\"Float64\" Name=\"offsets\" format=\"ascii\">" + offs +
           "</DataArray></Polys>";
  };
  write_file(p, vtp_with("NumberOfPoints=\"3\" NumberOfPolys=\"1\"", pts, polys("0 1 2", "3")));
  EXPECT_EQ(read_vtp(p).polys.size(), 1u);
  for (const auto& [conn, offs] :
       std::vector<std::pair<std::string, std::string>>{{"0 1 2", "1e300"},
                                                        {"0 1 2", "nan"},
                                                        {"0 1 2", "-3"},
                                                        {"0 1 2", "2.5"},
                                                        {"0 1 2", "18446744073709551616"},
                                                        {"0 1 nan", "3"},
                                                        {"0 1 1e300", "3"},
                                                        {"0 1 -1", "3"},
                                                        {"0 1 1.5", "3"}}) {
    SCOPED_TRACE(conn + " / " + offs);
    write_file(p, vtp_with("NumberOfPoints=\"3\" NumberOfPolys=\"1\"", pts, polys(conn, offs)));
    const std::string e = error_of([&] { read_vtp(p); });
    EXPECT_EQ(e.rfind(p.string() + ": ", 0), 0u) << e;
  }
}

// a UInt64-header zlib stream of one block whose header declares `declared` bytes and whose
// data inflates to `real` zero bytes
std::string zlib_stream(std::uint64_t declared, std::size_t real) {
  const std::string zeros(real, '\0');
  uLongf cap = compressBound(static_cast<uLong>(real));
  std::string z(cap, '\0');
  compress(reinterpret_cast<Bytef*>(z.data()), &cap, reinterpret_cast<const Bytef*>(zeros.data()),
           static_cast<uLong>(real));
  z.resize(cap);
  std::string s;
  for (std::uint64_t v : {std::uint64_t(1), declared, std::uint64_t(0), std::uint64_t(z.size())}) {
    for (int k = 0; k < 8; ++k) s.push_back(static_cast<char>((v >> (8 * k)) & 0xff));
  }
  return s + z;
}

TEST(BadInput, VtpZlibBombIsRejectedBeforeAllocating) {
  const fs::path p = tmp_dir() / "bomb.vtp";
  auto file = [](const std::string& np, const std::string& stream) {
    return "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" "
           "byte_order=\"LittleEndian\" header_type=\"UInt64\" "
           "compressor=\"vtkZLibDataCompressor\">\n<PolyData>\n<Piece NumberOfPoints=\"" +
           np +
           "\">\n<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" "
           "format=\"appended\" offset=\"0\"/></Points>\n</Piece>\n</PolyData>\n"
           "<AppendedData encoding=\"raw\">\n_" +
           stream + "\n</AppendedData>\n</VTKFile>\n";
  };
  // 4 GB declared for 2 points (48 bytes): more than the points need
  write_file(p, file("2", zlib_stream(std::uint64_t(4) << 30, 1 << 20)));
  std::string e = error_of([&] { read_vtp(p); });
  EXPECT_NE(e.find("bomb.vtp: array \"(unnamed)\": compression header declares 4294967296 "
                   "bytes, more than the 48 its declared values take"),
            std::string::npos)
      << e;
  // 200 million points need 4.8 GB; the 1 MiB of zeros compresses to about 1 KB, which can
  // never inflate to 4.8 GB
  write_file(p, file("200000000", zlib_stream(std::uint64_t(4800000000), 1 << 20)));
  e = error_of([&] { read_vtp(p); });
  EXPECT_NE(e.find("bomb.vtp: array \"(unnamed)\": compression header declares 4800000000 "
                   "bytes, more than its"),
            std::string::npos)
      << e;
  EXPECT_LT(fs::file_size(p), 12000u);
}

TEST(BadInput, SpecialFilesAreRefusedWithTheirName) {
  const fs::path d = tmp_dir();
  // /dev/zero behind each surface extension and as a centerline
  for (const char* name : {"zero.stl", "zero.obj", "zero.vtp", "zero.csv"}) {
    const fs::path link = d / name;
    fs::remove(link);
    fs::create_symlink("/dev/zero", link);
    const std::string e = error_of([&] {
      if (link.extension() == ".csv") {
        read_centerline(link);
      } else {
        read_surface(link);
      }
    });
    EXPECT_EQ(e, link.string() + ": cannot read: is a character device, not a regular file");
  }
  // a FIFO with no writer: refused at once, not waited on
  const fs::path fifo = d / "fifo.stl";
  fs::remove(fifo);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_EQ(error_of([&] { read_surface(fifo); }),
            fifo.string() + ": cannot read: is a FIFO, not a regular file");
  EXPECT_EQ(error_of([&] { read_stl(d); }),
            d.string() + ": cannot read: is a directory, not a regular file");
  // a sparse file larger than the cap: refused from its size, without reading it
  const fs::path big = d / "big.stl";
  { std::ofstream(big) << "solid x\n"; }
  fs::resize_file(big, kMaxInputFileBytes + 1);
  EXPECT_EQ(error_of([&] { read_surface(big); }),
            big.string() + ": file is larger than the limit of 256 MiB");
}

TEST(BadInput, ObjNonFiniteCoordinatesAreErrors) {
  const fs::path p = tmp_dir() / "nan.obj";
  for (const char* v :
       {"v nan 0 0", "v 0 inf 0", "v 0 0 -inf", "v 1e999 0 0", "v 0 -nan 0", "v 0 0 infinity"}) {
    SCOPED_TRACE(v);
    write_file(p, std::string("v 0 0 0\nv 1 0 0\n") + v + "\nf 1 2 3\n");
    const std::string e = error_of([&] { read_obj(p); });
    EXPECT_EQ(e.rfind(p.string() + ":3: OBJ: vertex 3 has a non-finite coordinate", 0), 0u) << e;
  }
  write_file(p, "v 0 0 0\nv 1 0 zero\nf 1 2 3\n");
  EXPECT_EQ(error_of([&] { read_obj(p); }),
            p.string() + ":2: OBJ: expected a number, found \"zero\"");
  write_file(p, "v 0 0 0\nv 1 0\nf 1 2 3\n");
  EXPECT_EQ(error_of([&] { read_obj(p); }),
            p.string() + ":2: OBJ: vertex needs 3 coordinates (v x y z)");
}

TEST(BadInput, ObjIndicesOfNoVertexAreErrors) {
  const fs::path p = tmp_dir() / "idx.obj";
  const std::string v = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"f 1 2 99999999999999999999", "face refers to vertex 99999999999999999999 of 3 read so far"},
      {"f 1 2 18446744073709551617", "face refers to vertex 18446744073709551617 of 3 read so far"},
      {"f 1 2 4294967297", "face refers to vertex 4294967297 of 3"},
      {"f 1 2 4", "face refers to vertex 4 of 3"},
      {"f 1 2 0", "face refers to vertex 0 of 3 read so far"},
      {"f 1 2 -4", "face refers to vertex -4 of 3 read so far"},
      {"f 1 2 x", "expected a vertex index, found \"x\""},
      {"f 1 2", "face with fewer than 3 vertices"}};
  for (const auto& [face, msg] : cases) {
    SCOPED_TRACE(face);
    write_file(p, v + face + "\n");
    EXPECT_EQ(error_of([&] { read_obj(p); }), p.string() + ":4: OBJ: " + msg);
  }
  // relative (negative) and v/vt/vn references resolve to the right vertices
  write_file(p, v + "vt 0 0\nvn 0 0 1\nf -3/1/1 -2//1 3/1\n");
  const TriangleMesh m = read_obj(p);
  ASSERT_EQ(m.triangles.size(), 1u);
  EXPECT_EQ(m.triangles[0], (std::array<int, 3>{0, 1, 2}));
}

TEST(BadInput, ObjMtllibIsNeverOpened) {
  const fs::path p = tmp_dir() / "mtl.obj";
  write_file(p,
             "mtllib ../../../../dev/zero\nmtllib /dev/zero\nusemtl x\n"
             "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  EXPECT_EQ(read_obj(p).triangles.size(), 1u);
}

TEST(Obj, LargePolygonIsFanTriangulatedInLinearTime) {
  // a convex 200,000-gon (quadratic ear clipping took 56 s on it); bench_readers times it
  const int n = 200000;
  std::string s;
  s.reserve(std::size_t(n) * 40);
  for (int i = 0; i < n; ++i) {
    const double a = 2 * kPi * i / n;
    s += "v ";
    s += std::to_string(std::cos(a));
    s += ' ';
    s += std::to_string(std::sin(a));
    s += " 0\n";
  }
  s += "f";
  for (int i = 1; i <= n; ++i) {
    s += ' ';
    s += std::to_string(i);
  }
  s += "\n";
  const fs::path p = tmp_dir() / "ngon.obj";
  write_file(p, s);
  const TriangleMesh m = read_obj(p);
  ASSERT_EQ(m.triangles.size(), std::size_t(n - 2));
  EXPECT_EQ(m.triangles[0], (std::array<int, 3>{0, 1, 2}));
  EXPECT_EQ(m.triangles.back(), (std::array<int, 3>{0, n - 2, n - 1}));
}

TEST(BadInput, MessagesQuoteAtMost60BytesOfTheInput) {
  const std::string junk(1 << 20, 'x');
  const fs::path stl = tmp_dir() / "long.stl";
  write_file(stl, "solid x\nfacet normal 0 0 1 " + junk + "\n");
  std::string e = error_of([&] { read_stl(stl); });
  EXPECT_NE(e.find("expected \"outer\", found \"" + junk.substr(0, 60) + "...\""),
            std::string::npos);
  EXPECT_LT(e.size(), 200u + stl.string().size()) << e.substr(0, 300);
  const fs::path obj = tmp_dir() / "long.obj";
  write_file(obj, "v 0 0 " + junk + "\n");
  e = error_of([&] { read_obj(obj); });
  EXPECT_LT(e.size(), 200u + obj.string().size()) << e.substr(0, 300);
  const fs::path vtp = tmp_dir() / "long.vtp";
  write_file(vtp, "<VTKFile type=\"" + junk + "\"></VTKFile>");
  e = error_of([&] { read_vtp(vtp); });
  EXPECT_NE(e.find("VTKFile type is \"" + junk.substr(0, 60) + "...\""), std::string::npos);
  EXPECT_LT(e.size(), 200u + vtp.string().size()) << e.substr(0, 300);
  const fs::path csv = tmp_dir() / "long.csv";
  write_file(csv, "0,0,0,1\n0,0," + junk + ",1\n");
  e = error_of([&] { read_centerline(csv); });
  EXPECT_LT(e.size(), 200u + csv.string().size()) << e.substr(0, 300);
}

}  // namespace
}  // namespace af
