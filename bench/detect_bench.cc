// irmocap_bench_detect: irmocap::BlobDetector::Detect against the usual OpenCV blob pipelines,
// on simulator frames (one camera 3.5 m from the volume, blobs 1.7-2.5 px radius, markers well
// separated), at 640x480 and 1280x1024 with 10, 50 and 200 blobs.
//
//   (a) irmocap  BlobDetector::Detect (camera = nullptr: no undistortion, like the baselines)
//   (b) cv-bin   cv::threshold(THRESH_BINARY) + cv::findContours(RETR_EXTERNAL, CHAIN_APPROX_NONE)
//                + cv::moments(contour) -> m10/m00 (the centroid of the binary blob outline)
//   (c) cv-grey  as (b), then grey-level cv::moments over each contour's bounding rect with the
//                weight irmocap uses, max(0, grey - threshold + 1)
//
// Same threshold for all: BlobDetectorOptions{}.threshold (foreground = grey >= threshold, so
// cv::threshold gets threshold - 1 because THRESH_BINARY keeps grey > thresh).
// Prints markdown tables on stdout. --quick: fewer repetitions.
// --centres: every centre on scenes that take every path of the splitter (to compare two builds);
// --split-accuracy [--seeds N]: the split centres' error against the truth; --profile WxHxN: one config.
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <functional>
#include <random>
#include <limits>
#include <string>
#include <vector>

#include "bench_common.h"
#include "irmocap/detect/blob_detector.h"
#include "irmocap/detect/static_mask.h"
#include "irmocap/source/synthetic.h"

namespace irmocap::bench {
namespace {

constexpr double kFocalPx = 1000.0;     // blob radius = 1000 * 7 mm / depth: 1.7-2.5 px at 2.8-4.2 m
constexpr double kMinDistancePx = 16.0; // centre to centre: gaps of >= 11 px between discs
constexpr int kFramesPerConfig = 8;     // distinct rendered frames, cycled through while timing

struct Frameset {
  std::vector<FrameBuffer> images;
  std::vector<std::vector<BlobTruth>> truth;  // per frame: the blobs fit for the error
};

using Centroids = std::vector<Vec2d>;

// (b) and (c): the OpenCV pipelines. Buffers are members so that they are reused like ours.
class OpenCvDetector {
 public:
  explicit OpenCvDetector(int threshold) : threshold_(threshold) {}

  void DetectBinary(const ImageView& image, Centroids* out) {
    Contours(image);
    out->clear();
    for (const auto& contour : contours_) {
      const cv::Moments m = cv::moments(contour);
      if (m.m00 > 0.0) {
        out->push_back({m.m10 / m.m00, m.m01 / m.m00});
      } else {  // 1-pixel or 1-pixel-wide blob: the outline has no area; average its points
        Vec2d sum(0.0);
        for (const cv::Point& p : contour) sum += Vec2d(p.x, p.y);
        out->push_back(sum / static_cast<double>(contour.size()));
      }
    }
  }

  void DetectGrey(const ImageView& image, Centroids* out) {
    Contours(image);
    out->clear();
    const cv::Mat grey = Wrap(image);
    for (const auto& contour : contours_) {
      const cv::Rect r = cv::boundingRect(contour);
      cv::subtract(grey(r), cv::Scalar(threshold_ - 1), weights_);  // saturating: background -> 0
      const cv::Moments m = cv::moments(weights_, false);
      if (m.m00 > 0.0) out->push_back({r.x + m.m10 / m.m00, r.y + m.m01 / m.m00});
    }
  }

  // Stages of (b), for the time breakdown.
  void ThresholdOnly(const ImageView& image) { cv::threshold(Wrap(image), binary_, threshold_ - 1, 255, cv::THRESH_BINARY); }
  void Contours(const ImageView& image) {
    ThresholdOnly(image);
    cv::findContours(binary_, contours_, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  }
  size_t NumContours() const { return contours_.size(); }

 private:
  static cv::Mat Wrap(const ImageView& image) {
    return cv::Mat(image.height, image.width, CV_8UC1, const_cast<uint8_t*>(image.data),
                   static_cast<size_t>(image.stride));
  }
  int threshold_;
  cv::Mat binary_, weights_;
  std::vector<std::vector<cv::Point>> contours_;
};

Frameset Render(int width, int height, int blobs, uint64_t seed) {
  Rig rig({BenchCamera("cam0", width, height, kFocalPx, 3500.0)});
  SyntheticOptions options;
  options.seed = seed;
  SyntheticRenderer renderer(rig, options);
  Frameset set;
  for (int f = 0; f < kFramesPerConfig; ++f) {
    const auto markers = SeparatedMarkers(rig[0], blobs, seed * 1000 + static_cast<uint64_t>(f), kMinDistancePx, 8.0,
                                          2800.0, 4200.0);
    set.images.emplace_back(width, height);
    std::vector<std::vector<BlobTruth>> truth;
    renderer.Render(static_cast<uint64_t>(f), markers, {}, {&set.images.back()}, &truth);
    std::vector<BlobTruth> fit;
    for (const BlobTruth& b : truth[0]) {
      if (b.marker < 0 || b.state != BlobState::kVisible || b.min_gap_px < 3.0) continue;
      if (!rig[0].model.InImage(b.pixel, b.radius_px + 1.0)) continue;  // disc fully inside
      fit.push_back(b);
    }
    set.truth.push_back(std::move(fit));
  }
  return set;
}

// `singles` isolated markers plus `merged` pairs whose discs touch or overlap (centres 1.5-2.2
// radii apart, at one depth): 50 blobs of which 10 merged = (40, 10), 60 markers.
Frameset RenderMerged(int width, int height, int singles, int merged, uint64_t seed, double margin_px = 8.0) {
  Rig rig({BenchCamera("cam0", width, height, kFocalPx, 3500.0)});
  SyntheticOptions options;
  options.seed = seed;
  SyntheticRenderer renderer(rig, options);
  const Rigid3 world_from_cam = rig[0].cam_from_world.Inverse();
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> spacing(1.5, 2.2), turn(0.0, 6.283185307179586);
  Frameset set;
  for (int f = 0; f < kFramesPerConfig; ++f) {
    auto markers = SeparatedMarkers(rig[0], singles + merged, seed * 1000 + static_cast<uint64_t>(f), kMinDistancePx,
                                    margin_px, 2800.0, 4200.0);
    for (int i = 0; i < merged; ++i) {
      const Vec3d in_cam = rig[0].cam_from_world * markers[static_cast<size_t>(i)];
      const double radius_px = kFocalPx * 7.0 / in_cam.z;
      const double angle = turn(rng), offset_mm = spacing(rng) * radius_px * in_cam.z / kFocalPx;
      markers.push_back(world_from_cam * (in_cam + Vec3d(std::cos(angle), std::sin(angle), 0.0) * offset_mm));
    }
    set.images.emplace_back(width, height);
    std::vector<std::vector<BlobTruth>> truth;
    renderer.Render(static_cast<uint64_t>(f), markers, {}, {&set.images.back()}, &truth);
    std::vector<BlobTruth> fit;
    for (const BlobTruth& b : truth[0]) {
      if (b.marker < 0 || b.state != BlobState::kVisible) continue;
      if (!rig[0].model.InImage(b.pixel, b.radius_px + 1.0)) continue;
      fit.push_back(b);
    }
    set.truth.push_back(std::move(fit));
  }
  return set;
}

// `blobs` separated markers among static reflections (6 glints, 2 strobe rings, 10 hot pixels),
// and the mask StaticMaskLearner learns from 60 frames of the same camera's empty volume.
struct ReflectionScene {
  Frameset set;
  std::vector<std::vector<Vec2d>> markers_px;  // per frame: every visible marker's centre
  ImageMask mask;
};

ReflectionScene RenderWithReflections(int width, int height, int blobs, uint64_t seed) {
  Rig rig({BenchCamera("cam0", width, height, kFocalPx, 3500.0)});
  SyntheticOptions options;
  options.seed = seed;
  options.glints_per_camera = 6;
  options.strobes_per_camera = 2;
  options.hot_pixels_per_camera = 10;
  SyntheticRenderer renderer(rig, options);
  ReflectionScene scene;
  StaticMaskLearner learner(width, height);
  FrameBuffer empty(width, height);
  std::vector<std::vector<BlobTruth>> truth;
  for (int f = 0; f < 60; ++f) {
    renderer.Render(static_cast<uint64_t>(1000 + f), {}, {}, {&empty}, &truth);
    learner.Add(empty.View());
  }
  scene.mask = learner.Finish().mask;
  for (int f = 0; f < kFramesPerConfig; ++f) {
    const auto markers = SeparatedMarkers(rig[0], blobs, seed * 1000 + static_cast<uint64_t>(f), kMinDistancePx, 8.0,
                                          2800.0, 4200.0);
    scene.set.images.emplace_back(width, height);
    renderer.Render(static_cast<uint64_t>(f), markers, {}, {&scene.set.images.back()}, &truth);
    std::vector<BlobTruth> fit;
    std::vector<Vec2d> all;
    for (const BlobTruth& b : truth[0]) {
      if (b.marker < 0 || b.state != BlobState::kVisible) continue;
      all.push_back(b.pixel);
      if (b.min_gap_px < 3.0 || !rig[0].model.InImage(b.pixel, b.radius_px + 1.0)) continue;
      fit.push_back(b);
    }
    scene.set.truth.push_back(std::move(fit));
    scene.markers_px.push_back(std::move(all));
  }
  return scene;
}

struct Accuracy {
  double rms_px = 0.0;
  double recall = 0.0;  // truth blobs with a detection within 1.5 px
  size_t truth = 0;
};

Accuracy Score(const std::vector<std::vector<BlobTruth>>& truth, const std::vector<Centroids>& found) {
  double sum_sq = 0.0;
  size_t matched = 0, total = 0;
  for (size_t f = 0; f < truth.size(); ++f) {
    for (const BlobTruth& t : truth[f]) {
      ++total;
      double best = std::numeric_limits<double>::infinity();
      for (const Vec2d& c : found[f]) best = std::min(best, glm::length(c - t.pixel));
      if (best <= 1.5) {
        sum_sq += best * best;
        ++matched;
      }
    }
  }
  Accuracy a;
  a.truth = total;
  a.recall = total ? static_cast<double>(matched) / static_cast<double>(total) : 0.0;
  a.rms_px = matched ? std::sqrt(sum_sq / static_cast<double>(matched)) : NAN;
  return a;
}

// --centres: every centre the detector reports on scenes that take every path of the splitter
// (touching pairs and triples, blobs the image edge cuts, the mask's walls, crescents, predicted
// markers), printed in full precision with the detector's running counts (slivers dropped, blobs
// rejected, ...) after each scene, to compare two builds' output line by line.
int PrintCentres() {
  std::vector<Marker2D> markers;
  size_t scene = 0;
  auto print = [&](const ImageView& image, BlobDetector& detector, const std::vector<Vec2d>* predicted) {
    detector.Detect(image, nullptr, &markers, predicted);
    for (const Marker2D& m : markers)
      std::printf("%zu %.17g %.17g area %.17g flux %.17g u %.17g merged %d split %d truncated %d peak %d round %.17g\n",
                  scene, m.pixel.x, m.pixel.y, m.area_px, m.flux, m.uncertainty_px, m.merged, m.split, m.truncated,
                  m.peak, m.roundness);
    const BlobDetectorStats& s = detector.stats();  // running totals: slivers dropped, blobs rejected, ...
    std::printf("%zu stats area %llu shape %llu merged %llu split %llu markers %llu slivers %llu truncated %llu "
                "beside_mask %llu\n", scene, static_cast<unsigned long long>(s.rejected_area),
                static_cast<unsigned long long>(s.rejected_shape), static_cast<unsigned long long>(s.merged),
                static_cast<unsigned long long>(s.split_blobs), static_cast<unsigned long long>(s.split_markers),
                static_cast<unsigned long long>(s.slivers), static_cast<unsigned long long>(s.truncated),
                static_cast<unsigned long long>(s.beside_mask));
    ++scene;
  };
  for (uint64_t seed = 99; seed < 107; ++seed) {
    for (const Frameset& set : {RenderMerged(640, 480, 40, 10, seed), RenderMerged(640, 480, 20, 60, seed, -2.0),
                                RenderMerged(1280, 1024, 50, 150, seed)}) {
      BlobDetector plain, crescents(BlobDetectorOptions{.crescents = true});
      for (size_t f = 0; f < set.images.size(); ++f) {
        std::vector<Vec2d> truth;
        for (const BlobTruth& b : set.truth[f]) truth.push_back(b.pixel);
        print(set.images[f].View(), plain, nullptr);
        print(set.images[f].View(), crescents, nullptr);
        print(set.images[f].View(), plain, &truth);
      }
    }
  }
  const ReflectionScene reflections = RenderWithReflections(640, 480, 80, 77);
  BlobDetector masked;
  masked.set_mask(reflections.mask);
  for (const FrameBuffer& image : reflections.set.images) print(image.View(), masked, nullptr);
  return 0;
}

// --split-accuracy [--seeds N]: the error of every centre the splitter gives against the truth, over N
// seeds of the touching-markers scenes (VGA 40 singles + 10 pairs, 1280x1024 50 singles + 150 pairs,
// plain detector): a split centre's error is its distance to the nearest true centre; singles' and
// recall over all true centres (a centre within 1.5 px), to compare two builds' accuracy.
int PrintSplitAccuracy(int seeds) {
  std::vector<Marker2D> markers;
  for (const bool large : {false, true}) {
    double split_sq = 0.0, single_sq = 0.0, worst_split = 0.0;
    size_t splits = 0, singles = 0, found = 0, total = 0, merged = 0;
    for (uint64_t seed = 99; seed < 99 + static_cast<uint64_t>(seeds); ++seed) {
      const Frameset set = large ? RenderMerged(1280, 1024, 50, 150, seed) : RenderMerged(640, 480, 40, 10, seed);
      BlobDetector detector;
      for (size_t f = 0; f < set.images.size(); ++f) {
        detector.Detect(set.images[f].View(), nullptr, &markers);
        for (const Marker2D& m : markers) {
          if (m.merged) {
            ++merged;
            continue;
          }
          double best = std::numeric_limits<double>::infinity();
          for (const BlobTruth& t : set.truth[f]) best = std::min(best, glm::length(m.pixel - t.pixel));
          if (best > 1.5) continue;
          if (m.split) {
            split_sq += best * best;
            worst_split = std::max(worst_split, best);
            ++splits;
          } else {
            single_sq += best * best;
            ++singles;
          }
        }
        for (const BlobTruth& t : set.truth[f]) {
          ++total;
          for (const Marker2D& m : markers)
            if (!m.merged && glm::length(m.pixel - t.pixel) <= 1.5) {
              ++found;
              break;
            }
        }
      }
    }
    std::printf("%s, %d seeds: split centres %zu RMS %.5f px (worst %.4f), singles %zu RMS %.5f px, merged left %zu, "
                "recall %.5f of %zu\n", large ? "1280x1024 50 + 150 pairs" : "640x480 40 + 10 pairs", seeds, splits,
                std::sqrt(split_sq / static_cast<double>(std::max<size_t>(1, splits))), worst_split, singles,
                std::sqrt(single_sq / static_cast<double>(std::max<size_t>(1, singles))), merged,
                static_cast<double>(found) / static_cast<double>(std::max<size_t>(1, total)), total);
  }
  return 0;
}

}  // namespace
}  // namespace irmocap::bench

int main(int argc, char** argv) {
  using namespace irmocap;
  using namespace irmocap::bench;
  const bool quick = HasFlag(argc, argv, "--quick");
  const double seconds = quick ? 0.15 : 0.8;  // per method and config
  const int threshold = BlobDetectorOptions{}.threshold;

  if (HasFlag(argc, argv, "--centres")) return PrintCentres();
  if (HasFlag(argc, argv, "--split-accuracy")) return PrintSplitAccuracy(std::atoi(FlagValue(argc, argv, "--seeds", "16")));

  // --profile WxHxN [--seconds S] [--merged] [--no-split]: only irmocap on that config, for perf record / perf stat.
  if (const char* spec = FlagValue(argc, argv, "--profile", nullptr)) {
    int w = 0, h = 0, n = 0;
    if (std::sscanf(spec, "%dx%dx%d", &w, &h, &n) != 3) {
      std::fprintf(stderr, "--profile wants WxHxN, e.g. 640x480x50\n");
      return 2;
    }
    const bool merged = HasFlag(argc, argv, "--merged");  // n blobs of which n / 5 merged pairs
    const Frameset set = merged ? RenderMerged(w, h, n - n / 5, n / 5, 99) : Render(w, h, n, 1);
    BlobDetector detector(BlobDetectorOptions{.split_merged = !HasFlag(argc, argv, "--no-split")});
    std::vector<Marker2D> markers;
    size_t k = 0;
    const auto t = Summarize(TimeCalls([&] { detector.Detect(set.images[k++ % set.images.size()].View(), nullptr, &markers); }, 20, 50,
                                       std::atof(FlagValue(argc, argv, "--seconds", "3"))));
    std::printf("%s: irmocap median %.1f us, p90 %.1f us, %zu calls\n", spec, t.median, t.p90, t.n);
    return 0;
  }

  struct Size {
    int w, h;
  };
  const Size sizes[] = {{640, 480}, {1280, 1024}};
  const int counts[] = {10, 50, 200};

  std::printf("OpenCV %s. ", CV_VERSION);
  std::printf("Detector: threshold %d (grey >= %d is foreground), focal %.0f px, camera 3.5 m, depth 2.8-4.2 m, "
              "%d frames per config cycled, %.2f s of calls per method and config after warm-up, methods taking turns in 8 rounds.\n\n",
              threshold, threshold, kFocalPx, kFramesPerConfig, seconds);
  std::printf("| image | blobs | irmocap median / p90 (us) | cv-bin (b) median / p90 (us) | cv-grey (c) median / p90 (us) "
              "| speedup vs (b) | RMS px irmocap / (b) / (c) | recall irmocap / (b) / (c) |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|\n");

  struct Breakdown {
    std::string config;
    double threshold_us, contours_us, binary_us, grey_us, irmocap_us;
    size_t contours;
  };
  std::vector<Breakdown> breakdowns;

  uint64_t seed = 1;
  for (const Size& size : sizes) {
    for (int count : counts) {
      const Frameset set = Render(size.w, size.h, count, seed++);
      BlobDetector detector;
      OpenCvDetector opencv(threshold);
      std::vector<Marker2D> markers;
      Centroids centroids;
      size_t k = 0;
      auto view = [&]() { return set.images[k++ % set.images.size()].View(); };

      // The methods take turns (8 rounds), so that a slow spell of the machine hits all of them.
      struct Method {
        std::function<void()> fn;
        double share;  // of `seconds` per round
        std::vector<double> us;
      };
      Method methods[] = {
          {[&] { detector.Detect(view(), nullptr, &markers); DoNotOptimize(markers.data()); }, 1.0, {}},
          {[&] { opencv.DetectBinary(view(), &centroids); DoNotOptimize(centroids.data()); }, 1.0, {}},
          {[&] { opencv.DetectGrey(view(), &centroids); DoNotOptimize(centroids.data()); }, 1.0, {}},
          {[&] { opencv.ThresholdOnly(view()); }, 0.5, {}},
          {[&] { opencv.Contours(view()); }, 0.5, {}},
      };
      constexpr int kRounds = 8;
      for (int round = 0; round < kRounds; ++round) {
        for (Method& m : methods) {
          const auto us = TimeCalls(m.fn, round == 0 ? 20 : 3, 10, seconds * m.share / kRounds);
          m.us.insert(m.us.end(), us.begin(), us.end());
        }
      }
      const auto t_ours = Summarize(methods[0].us), t_bin = Summarize(methods[1].us), t_grey = Summarize(methods[2].us);
      const auto t_thr = Summarize(methods[3].us), t_cont = Summarize(methods[4].us);

      // Accuracy (untimed).
      std::vector<Centroids> ours(set.images.size()), bin(set.images.size()), grey(set.images.size());
      for (size_t f = 0; f < set.images.size(); ++f) {
        detector.Detect(set.images[f].View(), nullptr, &markers);
        for (const Marker2D& m : markers) ours[f].push_back(m.pixel);
        opencv.DetectBinary(set.images[f].View(), &bin[f]);
        opencv.DetectGrey(set.images[f].View(), &grey[f]);
      }
      const Accuracy a_ours = Score(set.truth, ours), a_bin = Score(set.truth, bin), a_grey = Score(set.truth, grey);

      char config[64];
      std::snprintf(config, sizeof config, "%dx%d", size.w, size.h);
      std::printf("| %s | %d | %.1f / %.1f | %.1f / %.1f | %.1f / %.1f | %.2fx | %.3f / %.3f / %.3f | %.3f / %.3f / %.3f |\n",
                  config, count, t_ours.median, t_ours.p90, t_bin.median, t_bin.p90, t_grey.median, t_grey.p90,
                  t_bin.median / t_ours.median, a_ours.rms_px, a_bin.rms_px, a_grey.rms_px, a_ours.recall, a_bin.recall,
                  a_grey.recall);
      std::fflush(stdout);
      opencv.Contours(set.images[0].View());
      breakdowns.push_back({std::string(config) + ", " + std::to_string(count) + " blobs", t_thr.median, t_cont.median,
                            t_bin.median, t_grey.median, t_ours.median, opencv.NumContours()});
    }
  }

  // Touching markers: the splitter against today's detector (merged blobs flagged, not split)
  // and OpenCV, which report one centroid between the two.
  std::printf("\nTouching markers: 640x480, 40 isolated blobs + 10 merged pairs (centres 1.5-2.2 radii apart) = 50 "
              "blobs, 60 markers. RMS and recall over all 60 (a marker is found by a centre within 1.5 px; a merged "
              "blob's centroid lies between its two).\n\n");
  std::printf("| method | median / p90 (us) | RMS px | recall |\n|---|---:|---:|---:|\n");
  {
    const Frameset set = RenderMerged(640, 480, 40, 10, 99);
    BlobDetector splitting, flagging(BlobDetectorOptions{.split_merged = false});
    OpenCvDetector opencv(threshold);
    std::vector<Marker2D> markers;
    Centroids centroids;
    size_t k = 0;
    auto view = [&]() { return set.images[k++ % set.images.size()].View(); };
    struct Method {
      const char* name;
      std::function<void()> fn;
      std::vector<double> us;
    };
    Method methods[] = {
        {"irmocap, merged blobs split", [&] { splitting.Detect(view(), nullptr, &markers); DoNotOptimize(markers.data()); }, {}},
        {"irmocap, merged blobs flagged (before issue 15)", [&] { flagging.Detect(view(), nullptr, &markers); DoNotOptimize(markers.data()); }, {}},
        {"OpenCV cv-bin (b)", [&] { opencv.DetectBinary(view(), &centroids); DoNotOptimize(centroids.data()); }, {}},
        {"OpenCV cv-grey (c)", [&] { opencv.DetectGrey(view(), &centroids); DoNotOptimize(centroids.data()); }, {}},
    };
    constexpr int kRounds = 8;
    for (int round = 0; round < kRounds; ++round)
      for (Method& m : methods) {
        const auto us = TimeCalls(m.fn, round == 0 ? 20 : 3, 10, seconds / kRounds);
        m.us.insert(m.us.end(), us.begin(), us.end());
      }
    for (size_t i = 0; i < std::size(methods); ++i) {
      std::vector<Centroids> found(set.images.size());
      for (size_t f = 0; f < set.images.size(); ++f) {
        if (i < 2) {
          (i == 0 ? splitting : flagging).Detect(set.images[f].View(), nullptr, &markers);
          for (const Marker2D& m : markers)
            if (!m.merged) found[f].push_back(m.pixel);  // a merged blob is no marker's position
        } else {
          if (i == 2) opencv.DetectBinary(set.images[f].View(), &found[f]);
          else opencv.DetectGrey(set.images[f].View(), &found[f]);
        }
      }
      const Accuracy a = Score(set.truth, found);
      const auto t = Summarize(methods[i].us);
      std::printf("| %s | %.1f / %.1f | %.3f | %.3f |\n", methods[i].name, t.median, t.p90, a.rms_px, a.recall);
    }
  }

  // Static reflections: the learnt mask against none (every reflection a blob in every frame).
  std::printf("\nStatic reflections: 640x480, 50 markers among 6 glints, 2 strobe rings of other cameras and 10 hot "
              "pixels; the mask learnt from 60 frames of the empty volume. False blobs: detections farther than 1.5 px "
              "from every visible marker, per frame.\n\n");
  std::printf("| method | median / p90 (us) | RMS px | recall | false blobs per frame |\n|---|---:|---:|---:|---:|\n");
  {
    const ReflectionScene scene = RenderWithReflections(640, 480, 50, 77);
    BlobDetector masked, unmasked;
    masked.set_mask(scene.mask);
    std::vector<Marker2D> markers;
    size_t k = 0;
    auto view = [&]() { return scene.set.images[k++ % scene.set.images.size()].View(); };
    BlobDetector* detectors[] = {&masked, &unmasked};
    const char* names[] = {"irmocap, reflections masked", "irmocap, no mask"};
    std::vector<double> us[2];
    constexpr int kRounds = 8;
    for (int round = 0; round < kRounds; ++round)
      for (int i = 0; i < 2; ++i) {
        const auto t = TimeCalls([&] { detectors[i]->Detect(view(), nullptr, &markers); DoNotOptimize(markers.data()); },
                                 round == 0 ? 20 : 3, 10, seconds / kRounds);
        us[i].insert(us[i].end(), t.begin(), t.end());
      }
    for (int i = 0; i < 2; ++i) {
      std::vector<Centroids> found(scene.set.images.size());
      size_t false_blobs = 0;
      for (size_t f = 0; f < scene.set.images.size(); ++f) {
        detectors[i]->Detect(scene.set.images[f].View(), nullptr, &markers);
        for (const Marker2D& m : markers) {
          if (m.merged) continue;
          found[f].push_back(m.pixel);
          double best = std::numeric_limits<double>::infinity();
          for (const Vec2d& p : scene.markers_px[f]) best = std::min(best, glm::length(p - m.pixel));
          false_blobs += best > 1.5;
        }
      }
      const Accuracy a = Score(scene.set.truth, found);
      const auto t = Summarize(us[i]);
      std::printf("| %s | %.1f / %.1f | %.3f | %.3f | %.1f |\n", names[i], t.median, t.p90, a.rms_px, a.recall,
                  static_cast<double>(false_blobs) / static_cast<double>(scene.set.images.size()));
    }
  }

  std::printf("\nWhere the baseline's time goes (medians, us per frame): cv::threshold alone, + cv::findContours, "
              "+ cv::moments per contour (= b), grey moments instead (= c), and irmocap for reference.\n\n");
  std::printf("| config | threshold | threshold + findContours | (b) full | (c) full | irmocap | contours |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|\n");
  for (const Breakdown& b : breakdowns) {
    std::printf("| %s | %.1f | %.1f | %.1f | %.1f | %.1f | %zu |\n", b.config.c_str(), b.threshold_us, b.contours_us,
                b.binary_us, b.grey_us, b.irmocap_us, b.contours);
  }
  return 0;
}
