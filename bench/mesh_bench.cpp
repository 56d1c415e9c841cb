// CT anatomy benchmarks (issue 3): loading and preprocessing a ~100k/190k-triangle aorta, one
// distance query, a 200-node guidewire step in the abdominal aorta, and the memory of the
// acceleration structure of a 220 x 134 x 272 mm aorta-sized vessel.
//   build/bin/bench_mesh [--benchmark_filter=...]
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <random>

#include "angioforce/mesh/mesh_lumen.hpp"
#include "angioforce/mesh/mesh_vessel.hpp"
#include "angioforce/mesh/surface.hpp"
#include "angioforce/sim/model.hpp"

namespace af {
namespace {

namespace fs = std::filesystem;
const std::string kData = std::string(AF_DATA_DIR) + "/vessels/";

nlohmann::json aorta_json(const std::string& surface) {
  return {{"type", "mesh"},
          {"surface", surface},
          {"centerline", kData + "abdominal-aorta-vmtk/aorta-centerline.vtp"},
          {"units", "mm"},
          {"access", {{"open_end", 2}}},
          {"inlet_flow_l_per_min", 1.0}};
}

// the shared aorta subdivided `levels` times (4^levels x 11,887 triangles), written as binary STL
std::string subdivided_aorta(int levels) {
  const fs::path p =
      fs::temp_directory_path() / ("angioforce-aorta-x" + std::to_string(levels) + ".stl");
  if (!fs::exists(p)) {
    TriangleMesh m = read_surface(kData + "abdominal-aorta-vmtk/aorta-surface-open-ends.stl");
    // weld first so that subdivision shares the midpoints of shared edges
    SurfaceOptions o;
    PreparedSurface ps = prepare_surface(m, o, "aorta");
    TriangleMesh s = ps.mesh;
    for (int i = 0; i < levels; ++i) s = subdivide_midpoint(s);
    write_stl_binary(p, s);
  }
  return p.string();
}

// read + weld + winding + open ends + distance field + VMTK centerline + index
void BM_LoadAndPreprocess(benchmark::State& state) {
  const std::string file = subdivided_aorta(static_cast<int>(state.range(0)));
  MeshVesselInfo info;
  double cpu = 0;
  for (auto _ : state) {
    const std::clock_t c0 = std::clock();  // process CPU time: all threads
    MeshVessel mv = load_mesh_vessel(aorta_json(file), "/", info);
    benchmark::DoNotOptimize(mv.lumen.get());
    cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
  }
  state.counters["process_cpu_s"] = cpu;
  state.counters["wall_s"] = info.load_seconds;
  state.counters["triangles"] = info.report.n_triangles;
  state.counters["sdf_s"] = info.sdf.build_seconds;
  state.counters["grid_MB"] = info.sdf.bytes_grid / 1048576.0;
}
BENCHMARK(BM_LoadAndPreprocess)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(1);

const MeshVessel& aorta() {
  static const MeshVessel mv =
      load_mesh_vessel(aorta_json("abdominal-aorta-vmtk/aorta-surface-open-ends.stl"), kData);
  return mv;
}

// random points in the lumen and the wall band (near the centerline, up to 1.2 R off it)
std::vector<Vec3> lumen_points(const Lumen& lumen, int n) {
  std::mt19937 rng(7);
  const CenterlineTree& t = lumen.centerline();
  std::vector<Vec3> pts;
  std::uniform_int_distribution<int> ub(0, static_cast<int>(t.branches.size()) - 1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  while (static_cast<int>(pts.size()) < n) {
    const Branch& b = t.branches[ub(rng)];
    const std::size_t i = static_cast<std::size_t>((u(rng) + 1) * 0.5 * (b.points.size() - 1));
    pts.push_back(b.points[i] + 1.2 * b.radius[i] * Vec3(u(rng), u(rng), u(rng)) / std::sqrt(3.0));
  }
  return pts;
}

void BM_DistanceQuery(benchmark::State& state) {
  const Lumen& lumen = *aorta().lumen;
  const std::vector<Vec3> pts = lumen_points(lumen, 4096);
  std::size_t i = 0;
  LumenSample s;
  std::int32_t hint = -1;
  for (auto _ : state) {
    lumen.query_batch(std::span<const Vec3>(&pts[i & 4095], 1), std::span<LumenSample>(&s, 1),
                      std::span<std::int32_t>(&hint, 1));
    benchmark::DoNotOptimize(s.clearance);
    ++i;
  }
}
BENCHMARK(BM_DistanceQuery);

void BM_QueryBatch200(benchmark::State& state) {
  const Lumen& lumen = *aorta().lumen;
  const std::vector<Vec3> pts = lumen_points(lumen, 200);
  std::vector<LumenSample> out(200);
  std::vector<std::int32_t> hints(200, -1);
  for (auto _ : state) {
    lumen.query_batch(pts, out, hints);
    benchmark::DoNotOptimize(out.data());
  }
}
BENCHMARK(BM_QueryBatch200);

// a 200-node 0.035" guidewire, 60 mm in from the left iliac end, moving back and forth
void BM_Step200NodesInTheAorta(benchmark::State& state) {
  ModelSpec spec;
  spec.lumen = aorta().lumen;
  spec.access = aorta().access;
  spec.instrument = instrument_preset("guidewire-035");
  spec.instrument.length = 0.2;
  spec.instrument.n_nodes = 200;
  const Model m = build_model(spec);
  State s = make_state(m);
  Workspace w = make_workspace(m);
  feed_to(m, s, w, DeviceInput{0.06, 0.0}, 1.0);
  int k = 0;
  int contacts = 0;
  for (auto _ : state) {
    const double q = 0.06 + 1e-3 * std::sin(1e-3 * k++);
    step(m, s, w, DeviceInput{q, 0.0});
    contacts = s.report.contacts;
  }
  state.counters["contacts"] = contacts;
}
BENCHMARK(BM_Step200NodesInTheAorta)->Unit(benchmark::kMicrosecond);

// a tube along an aorta-like path (root, arch, descending aorta, iliac) filling a
// 220 x 134 x 272 mm box, radius 13 -> 5 mm: the acceleration structure's memory
TriangleMesh aorta_sized_tube(CenterlineTree& tree, int na = 48) {
  std::vector<Vec3> ctrl = {{208, 60, 150},  {205, 70, 180}, {190, 90, 240}, {150, 110, 255},
                            {110, 100, 200}, {100, 60, 60},  {12, 12, 12}};
  std::vector<double> rad = {13, 13, 12, 11, 10, 8, 5};
  // densify (Catmull-Rom), scale the path to the box, sweep rings with parallel-transported frames
  std::vector<Vec3> path;
  std::vector<double> r;
  for (std::size_t i = 0; i + 1 < ctrl.size(); ++i) {
    const Vec3 p0 = ctrl[i ? i - 1 : 0], p1 = ctrl[i], p2 = ctrl[i + 1],
               p3 = ctrl[std::min(i + 2, ctrl.size() - 1)];
    const int n = static_cast<int>((p2 - p1).norm());
    for (int k = 0; k < n; ++k) {
      const double t = double(k) / n, t2 = t * t, t3 = t2 * t;
      path.push_back(0.5 * ((2 * p1) + (-p0 + p2) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t2 +
                            (-p0 + 3 * p1 - 3 * p2 + p3) * t3));
      r.push_back(rad[i] + t * (rad[i + 1] - rad[i]));
    }
  }
  path.push_back(ctrl.back());
  r.push_back(rad.back());
  Vec3 lo = path[0], hi = path[0];
  for (std::size_t i = 0; i < path.size(); ++i) {
    lo = lo.cwiseMin(path[i] - Vec3::Constant(r[i]));
    hi = hi.cwiseMax(path[i] + Vec3::Constant(r[i]));
  }
  const Vec3 target(220, 134, 272);
  for (std::size_t i = 0; i < path.size(); ++i) {
    const Vec3 c = path[i] - lo - Vec3::Constant(r[i]);
    const Vec3 inner = hi - lo - 2 * Vec3::Constant(r[i]);
    path[i] = Vec3::Constant(r[i]) +
              c.cwiseProduct((target - 2 * Vec3::Constant(r[i])).cwiseQuotient(inner));
  }
  TriangleMesh m;
  Vec3 t0 = (path[1] - path[0]).normalized();
  Vec3 u = any_orthogonal(t0);
  for (std::size_t i = 0; i < path.size(); ++i) {
    const Vec3 t = (path[std::min(i + 1, path.size() - 1)] - path[i ? i - 1 : 0]).normalized();
    u = (u - u.dot(t) * t).normalized();
    const Vec3 v = t.cross(u);
    for (int a = 0; a < na; ++a) {
      const double ang = 2 * kPi * a / na;
      m.vertices.push_back((path[i] + r[i] * (std::cos(ang) * u + std::sin(ang) * v)) * 1e-3);
    }
  }
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    for (int a = 0; a < na; ++a) {
      const int p = static_cast<int>(i * na), q = static_cast<int>((i + 1) * na);
      const int a1 = (a + 1) % na;
      m.triangles.push_back({p + a, q + a1, p + a1});
      m.triangles.push_back({p + a, q + a, q + a1});
    }
  }
  Branch b;
  b.name = "aorta";
  for (std::size_t i = 0; i < path.size(); ++i) {
    b.points.push_back(path[i] * 1e-3);
    b.radius.push_back(r[i] * 1e-3);
    b.wall_thickness.push_back(0.4e-3);
  }
  tree.branches = {b};
  return m;
}

void BM_AortaSizedAccelerationStructure(benchmark::State& state) {
  CenterlineTree tree;
  const TriangleMesh m = aorta_sized_tube(tree);
  const PreparedSurface ps = prepare_surface(m, {}, "aorta-sized tube");
  SdfOptions opt;
  opt.resolution = state.range(0) * 1e-6;
  std::size_t grid = 0, bvh = 0, index = 0;
  for (auto _ : state) {
    auto f = std::make_shared<SurfaceField>(ps, opt);
    MeshLumen lumen(f, tree);
    grid = f->stats().bytes_grid;
    bvh = f->stats().bytes_bvh;
    index = lumen.centerline_index_bytes();
  }
  const Vec3 ext = ps.report.hi - ps.report.lo;
  state.counters["box_x_mm"] = ext.x() * 1e3;
  state.counters["box_y_mm"] = ext.y() * 1e3;
  state.counters["box_z_mm"] = ext.z() * 1e3;
  state.counters["triangles"] = ps.report.n_triangles;
  state.counters["grid_MB"] = grid / 1048576.0;
  state.counters["bvh_MB"] = bvh / 1048576.0;
  state.counters["index_MB"] = index / 1048576.0;
  state.counters["total_MB"] = (grid + bvh + index) / 1048576.0;
}
BENCHMARK(BM_AortaSizedAccelerationStructure)
    ->Arg(500)
    ->Arg(250)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

// load + preprocess of an arch-sized CT surface: the aorta-sized tube with 104 vertices a ring
// (97k triangles, 220 x 134 x 272 mm), entered at its small end, with the centerline supplied
// as a CSV file (arg 0) or computed from the surface (arg 1). Target: <= 5 s for 100k triangles.
void BM_LoadArchSized(benchmark::State& state) {
  const bool computed = state.range(0) == 1;
  const fs::path dir = fs::temp_directory_path() / "angioforce-arch-sized";
  fs::create_directories(dir);
  const fs::path stl = dir / "arch.stl", csv = dir / "arch-centerline.csv";
  {
    CenterlineTree tree;
    TriangleMesh m = aorta_sized_tube(tree, 104);
    scale_mesh(m, 1e3);
    write_stl_binary(stl, m);
    std::ofstream f(csv);
    f.precision(17);
    f << "x,y,z,radius\n";
    const Branch& b = tree.branches[0];
    for (std::size_t i = 0; i < b.points.size(); ++i) {
      const Vec3 q = b.points[i] * 1e3;
      f << q.x() << ',' << q.y() << ',' << q.z() << ',' << b.radius[i] * 1e3 << '\n';
    }
  }
  nlohmann::json j = {
      {"type", "mesh"}, {"surface", stl.string()}, {"units", "mm"}, {"access", {{"open_end", 1}}}};
  if (!computed) j["centerline"] = csv.string();
  MeshVesselInfo info;
  double cpu = 0;
  for (auto _ : state) {
    info = MeshVesselInfo{};
    const std::clock_t c0 = std::clock();  // process CPU time: all threads
    MeshVessel mv = load_mesh_vessel(j, "/", info);
    benchmark::DoNotOptimize(mv.lumen.get());
    cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
  }
  state.counters["process_cpu_s"] = cpu;
  state.counters["wall_s"] = info.load_seconds;
  state.counters["triangles"] = info.report.n_triangles;
  state.counters["sdf_s"] = info.sdf.build_seconds;
  state.counters["centerline_s"] = info.centerline_seconds;
  state.counters["read_s"] = info.read_seconds;
  state.counters["surface_s"] = info.surface_seconds;
  state.counters["index_s"] = info.index_seconds;
  state.counters["sdf_coarse_s"] = info.sdf.coarse_seconds;
  state.counters["far_nodes"] = info.sdf.n_far_nodes;
  state.counters["deep_nodes"] = info.sdf.n_deep_nodes;
  state.counters["fine_nodes"] = info.sdf.n_bricks_active * 729.0;
}
BENCHMARK(BM_LoadArchSized)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace af

// reading one OBJ polygon of n vertices (a convex n-gon): fan triangulation is linear in n,
// where the ear clipping used before took 56 s at n = 200,000
void BM_ObjLargePolygon(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::string s;
  for (int i = 0; i < n; ++i) {
    const double a = 6.283185307179586 * i / n;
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
  s += '\n';
  const auto path =
      std::filesystem::temp_directory_path() / ("af_bench_ngon_" + std::to_string(n) + ".obj");
  std::FILE* f = std::fopen(path.c_str(), "wb");
  std::fwrite(s.data(), 1, s.size(), f);
  std::fclose(f);
  for (auto _ : state) benchmark::DoNotOptimize(af::read_obj(path).triangles.size());
  std::filesystem::remove(path);
  state.SetComplexityN(n);
}
BENCHMARK(BM_ObjLargePolygon)
    ->RangeMultiplier(4)
    ->Range(12500, 200000)
    ->Unit(benchmark::kMillisecond)
    ->Complexity(benchmark::oN);

BENCHMARK_MAIN();
