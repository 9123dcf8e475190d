// irmocap_bench_triangulate: irmocap::Triangulate per point for 2, 4 and 8 cameras.
//
// Geometry: the thesis-like arc rig (VGA, f = 620 px, 3.5 m from the volume), random points in
// a 1.4 m box around the volume centre, projected into every camera with Gaussian pixel noise
// (sigma 0.2 px); only points every camera sees are kept. Timed: default Triangulate (linear
// ray solution + 3 Gauss-Newton steps) and the linear step alone (refine_iterations = 0).
//
// --export DIR writes, per camera count N, DIR/rig_N.toml (Rig::Save) and DIR/obs_N.csv
// (x_mm,y_mm,z_mm,u0,v0,...,u{N-1},v{N-1}; ideal pixels) so that triangulate_numpy.py runs on
// exactly the same observations. Prints a markdown table on stdout. --quick: fewer repetitions.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <vector>

#include "bench_common.h"
#include "irmocap/reconstruct/triangulate.h"

int main(int argc, char** argv) {
  using namespace irmocap;
  using namespace irmocap::bench;
  const bool quick = HasFlag(argc, argv, "--quick");
  const std::string export_dir = FlagValue(argc, argv, "--export", "");
  const double seconds = quick ? 0.15 : 1.0;
  constexpr int kPoints = 20000;
  constexpr int kBatch = 1000;  // points per timed sample
  constexpr double kNoisePx = 0.2;

  if (!export_dir.empty()) std::filesystem::create_directories(export_dir);
  std::printf("Triangulation: %d random points, noise %.1f px, timed in batches of %d points, %.1f s per variant.\n\n",
              kPoints, kNoisePx, kBatch, seconds);
  std::printf("| cameras | Triangulate (3 GN steps) median / p90 (us/point) | linear only median / p90 (us/point) "
              "| 3D RMS error (mm) GN / linear | reprojection RMS (px) |\n");
  std::printf("|---:|---:|---:|---:|---:|\n");

  for (int n : {2, 4, 8}) {
    const Rig rig = ArcRig(n);
    std::mt19937_64 rng(42 + static_cast<uint64_t>(n));
    std::normal_distribution<double> noise(0.0, kNoisePx);
    std::uniform_real_distribution<double> u(-700.0, 700.0);
    std::vector<Vec3d> truth;
    std::vector<Observation> observations;  // n per point
    while (static_cast<int>(truth.size()) < kPoints) {
      const Vec3d x(u(rng), u(rng), 1000.0 + u(rng));
      std::vector<Observation> views;
      for (const Camera& camera : rig.cameras()) {
        const Vec2d p = camera.ProjectWorld(x);
        if (!camera.model.InImage(p)) break;
        views.push_back({&camera, p + Vec2d(noise(rng), noise(rng))});
      }
      if (static_cast<int>(views.size()) != n) continue;
      truth.push_back(x);
      observations.insert(observations.end(), views.begin(), views.end());
    }
    const std::span<const Observation> all(observations);
    auto point = [&](size_t i) { return all.subspan(i * static_cast<size_t>(n), static_cast<size_t>(n)); };

    std::vector<TriangulationResult> results(kPoints);
    size_t next = 0;
    auto batch = [&](int iterations) {
      return [&, iterations] {
        for (int i = 0; i < kBatch; ++i) {
          results[next] = Triangulate(point(next), iterations);
          next = (next + 1) % kPoints;
        }
        DoNotOptimize(results.data());
      };
    };
    auto per_point = [&](std::vector<double> us) {
      for (double& v : us) v /= kBatch;
      return Summarize(std::move(us));
    };
    const Summary gn = per_point(TimeCalls(batch(3), 5, 20, seconds));
    const Summary linear = per_point(TimeCalls(batch(0), 5, 20, seconds));

    double sq_gn = 0.0, sq_lin = 0.0, sq_reproj = 0.0;
    for (size_t i = 0; i < truth.size(); ++i) {
      const TriangulationResult r = Triangulate(point(i));
      const TriangulationResult l = Triangulate(point(i), 0);
      sq_gn += glm::dot(r.point - truth[i], r.point - truth[i]);
      sq_lin += glm::dot(l.point - truth[i], l.point - truth[i]);
      sq_reproj += r.rms_error_px * r.rms_error_px;
    }
    const double m = static_cast<double>(truth.size());
    std::printf("| %d | %.3f / %.3f | %.3f / %.3f | %.3f / %.3f | %.3f |\n", n, gn.median, gn.p90, linear.median,
                linear.p90, std::sqrt(sq_gn / m), std::sqrt(sq_lin / m), std::sqrt(sq_reproj / m));
    std::fflush(stdout);

    if (!export_dir.empty()) {
      const std::filesystem::path dir(export_dir);
      rig.Save(dir / ("rig_" + std::to_string(n) + ".toml"));
      std::ofstream csv(dir / ("obs_" + std::to_string(n) + ".csv"));
      csv.precision(17);
      csv << "x_mm,y_mm,z_mm";
      for (int c = 0; c < n; ++c) csv << ",u" << c << ",v" << c;
      csv << "\n";
      for (size_t i = 0; i < truth.size(); ++i) {
        csv << truth[i].x << "," << truth[i].y << "," << truth[i].z;
        for (const Observation& o : point(i)) csv << "," << o.undistorted_px.x << "," << o.undistorted_px.y;
        csv << "\n";
      }
    }
  }
  return 0;
}
