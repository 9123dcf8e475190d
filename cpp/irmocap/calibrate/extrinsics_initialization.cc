#include "irmocap/calibrate/extrinsics_initialization.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "irmocap/calibrate/bundle_adjustment.h"
#include "irmocap/reconstruct/triangulate.h"
#include "irmocap/util/check.h"

namespace irmocap {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Undistorted normalized coordinates of every blob: [frame][camera][blob].
using NormalizedBlobs = std::vector<std::vector<std::vector<Vec2d>>>;

NormalizedBlobs Normalize(const WandRecording& recording) {
  NormalizedBlobs out(recording.frames.size());
  for (size_t f = 0; f < recording.frames.size(); ++f) {
    out[f].resize(recording.num_cameras());
    for (size_t c = 0; c < recording.num_cameras(); ++c) {
      for (const Vec2d& px : recording.frames[f].blobs_px[c])
        out[f][c].push_back(recording.intrinsics[c].NormalizedFromPixel(px));
    }
  }
  return out;
}

Vec2d Centre(const std::vector<Vec2d>& blobs) {
  Vec2d sum(0.0);
  for (const Vec2d& b : blobs) sum += b;
  return sum / static_cast<double>(blobs.size());
}

double MeanFocal(const CameraModel& a, const CameraModel& b) { return 0.25 * (a.fx + a.fy + b.fx + b.fy); }

Rigid3 RigidFromCv(const cv::Mat& rotation, const cv::Mat& translation) {
  Rigid3 pose;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) pose.rotation[c][r] = rotation.at<double>(r, c);
    pose.translation[r] = translation.at<double>(r);
  }
  return pose;
}

// Sampson distance (normalized units) of x2^T E x1 = 0.
double Sampson(const cv::Matx33d& e, const Vec2d& n1, const Vec2d& n2) {
  const cv::Vec3d x1(n1.x, n1.y, 1.0), x2(n2.x, n2.y, 1.0);
  const cv::Vec3d ex1 = e * x1, etx2 = e.t() * x2;
  const double v = x2.dot(ex1);
  return std::abs(v) / std::sqrt(ex1[0] * ex1[0] + ex1[1] * ex1[1] + etx2[0] * etx2[0] + etx2[1] * etx2[1]);
}

// Relative pose cam_b_from_cam_a from normalized correspondences; false if it fails.
bool RelativePose(const std::vector<cv::Point2d>& a, const std::vector<cv::Point2d>& b, double threshold,
                  cv::Matx33d& essential, Rigid3& b_from_a) {
  if (a.size() < 8) return false;
  cv::Mat mask;
  const cv::Mat e = cv::findEssentialMat(a, b, cv::Mat::eye(3, 3, CV_64F), cv::RANSAC, 0.9999, threshold, mask);
  if (e.rows != 3 || e.cols != 3) return false;  // several solutions stacked or none: degenerate
  cv::Mat rotation, translation;
  const int inliers = cv::recoverPose(e, a, b, cv::Mat::eye(3, 3, CV_64F), rotation, translation, mask);
  if (inliers < 8) return false;
  essential = cv::Matx33d(e);
  b_from_a = RigidFromCv(rotation, translation);
  return true;
}

// Triangulated wand ends per frame in the "label" order of the first labelled camera: NaN = not yet.
struct Triangulated {
  std::vector<std::array<Vec3d, 2>> ends;
  // [frame][camera]: blob index of end 0 in that camera (0 or 1), -1 = not paired.
  std::vector<std::vector<int>> end0_blob;
};

class Initializer {
 public:
  Initializer(const WandRecording& recording, const ExtrinsicsInitializationOptions& options)
      : recording_(recording), options_(options), normalized_(Normalize(recording)), ends_(recording.markers_per_frame()) {
    result_.cameras.resize(recording.num_cameras());
    for (size_t c = 0; c < recording.num_cameras(); ++c) {
      result_.cameras[c].name = recording.camera_names[c];
      result_.cameras[c].model = recording.intrinsics[c];
    }
    result_.posed.assign(recording.num_cameras(), false);
    tri_.ends.assign(recording.frames.size(), {Vec3d(kNaN), Vec3d(kNaN)});
    tri_.end0_blob.assign(recording.frames.size(), std::vector<int>(recording.num_cameras(), -1));
  }

  InitialExtrinsics Run() {
    if (!InitialPair()) return result_;
    while (true) {
      // A camera that sees enough triangulated frames: PnP. Otherwise (a ring or a chain of
      // volumes where it sees the wand only together with one placed camera at a time) the edge
      // of the pair graph from a placed camera with the most shared frames, i.e. a maximum
      // spanning tree grown from the first pair: the pair's relative pose composed onto the
      // placed camera, the scale from the wand.
      // PnP failing (intrinsics far off throw the ends out of its RANSAC) falls back to the pair.
      const int next = NextCamera();
      if (next >= 0 && AddCamera(static_cast<size_t>(next))) continue;
      size_t from = 0, to = 0;
      if (ends_ != 2 || !StrongestEdgeFromPosed(from, to)) break;
      if (next >= 0) result_.reasons.pop_back();  // AddCamera's; the pair decides now
      if (!AddCameraByPair(from, to)) break;
    }
    for (size_t c = 0; c < result_.posed.size(); ++c) {
      if (!result_.posed[c]) result_.reasons.push_back(WhyNotPlaced(c));
    }
    result_.ok = result_.reasons.empty();
    return result_;
  }

 private:
  size_t CountUsable(size_t c) const {
    size_t n = 0;
    for (size_t f = 0; f < recording_.frames.size(); ++f) n += recording_.Usable(f, c);
    return n;
  }
  size_t SharedWithPosed(size_t c) const {
    size_t n = 0;
    for (size_t f = 0; f < recording_.frames.size(); ++f) n += recording_.Usable(f, c) && std::isfinite(tri_.ends[f][0].x);
    return n;
  }

  size_t SharedFrames(size_t i, size_t j) const {
    size_t count = 0;
    for (size_t f = 0; f < recording_.frames.size(); ++f) count += recording_.Usable(f, i) && recording_.Usable(f, j);
    return count;
  }

  // The (placed, unplaced) pair sharing the most frames, if it shares enough; ties: lowest indices.
  bool StrongestEdgeFromPosed(size_t& from, size_t& to) const {
    size_t best = 0;
    for (size_t i = 0; i < result_.posed.size(); ++i) {
      if (!result_.posed[i]) continue;
      for (size_t j = 0; j < result_.posed.size(); ++j) {
        if (result_.posed[j]) continue;
        const size_t shared = SharedFrames(i, j);
        if (shared > best) {
          best = shared;
          from = i;
          to = j;
        }
      }
    }
    return best >= static_cast<size_t>(options_.min_shared_frames);
  }

  // Why camera c has no place, naming the camera it overlaps most and what to do.
  std::string WhyNotPlaced(size_t c) const {
    size_t best = 0, partner = c;
    for (size_t j = 0; j < result_.posed.size(); ++j) {
      if (j == c) continue;
      const size_t shared = SharedFrames(c, j);
      if (shared > best) {
        best = shared;
        partner = j;
      }
    }
    const std::string& name = recording_.camera_names[c];
    if (best < static_cast<size_t>(options_.min_shared_frames)) {
      return StrCat(name, " has no path to the other cameras: it saw the wand in ", CountUsable(c), " frames but ",
                    partner == c ? std::string("never together with another camera")
                                 : StrCat("together with another camera in at most ", best, " (",
                                          recording_.camera_names[partner], ")"),
                    ", and it needs ", options_.min_shared_frames,
                    " with one of them: wave the wand where its view overlaps a neighbour's",
                    partner == c ? std::string() : StrCat(" (", recording_.camera_names[partner], "'s)"),
                    ", or leave it out of the rig");
    }
    return StrCat(name, " could not be placed: it saw the wand in ", CountUsable(c), " frames, ", SharedWithPosed(c),
                  " of them together with placed cameras and ", best, " with ", recording_.camera_names[partner],
                  " (needs ", options_.min_shared_frames, "): wave the wand where it and the other cameras overlap");
  }

  // Relative pose of camera j from camera i's frames shared with it (essential matrix from the
  // wand centres, the ends paired by it, again from the ends; see InitialPair), unit baseline.
  bool PairPose(size_t i, size_t j, Rigid3& j_from_i) {
    const double focal = MeanFocal(recording_.intrinsics[i], recording_.intrinsics[j]);
    std::vector<cv::Point2d> a, b;
    std::vector<size_t> frames;
    for (size_t f = 0; f < recording_.frames.size(); ++f) {
      if (!recording_.Usable(f, i) || !recording_.Usable(f, j)) continue;
      const Vec2d ca = Centre(normalized_[f][i]), cb = Centre(normalized_[f][j]);
      a.emplace_back(ca.x, ca.y);
      b.emplace_back(cb.x, cb.y);
      frames.push_back(f);
    }
    cv::Matx33d essential;
    if (!RelativePose(a, b, options_.centre_threshold_px / focal, essential, j_from_i)) return false;
    for (int pass = 0; pass < 2; ++pass) {
      a.clear();
      b.clear();
      for (size_t f : frames) {
        const auto& na = normalized_[f][i];
        const auto& nb = normalized_[f][j];
        const double straight = Sampson(essential, na[0], nb[0]) + Sampson(essential, na[1], nb[1]);
        const double crossed = Sampson(essential, na[0], nb[1]) + Sampson(essential, na[1], nb[0]);
        if (std::max(straight, crossed) < 3.0 * std::min(straight, crossed) + 2.0 / focal) continue;  // ambiguous
        const int partner0 = straight < crossed ? 0 : 1;
        for (int k = 0; k < 2; ++k) {
          a.emplace_back(na[k].x, na[k].y);
          const Vec2d& m = nb[k == 0 ? partner0 : 1 - partner0];
          b.emplace_back(m.x, m.y);
        }
      }
      if (!RelativePose(a, b, options_.end_threshold_px / focal, essential, j_from_i)) return false;
    }
    return true;
  }

  // Places camera `to` from its pair with placed camera `from` (a wand: the scale from its length).
  bool AddCameraByPair(size_t from, size_t to) {
    Rigid3 to_from_from;
    if (!PairPose(from, to, to_from_from)) return FailPair(from, to);
    // The wand in the pair's frame (camera `from` at the origin, unit baseline): its median
    // length sets the baseline in mm.
    Camera a = result_.cameras[from], b = result_.cameras[to];
    a.cam_from_world = Rigid3{};
    b.cam_from_world = to_from_from;
    // Each shared frame's ends in the pair's frame, paired by the smaller triangulation error.
    std::vector<double> lengths;
    std::vector<Observation> observations;
    BundleProblem pair;
    for (size_t f = 0; f < recording_.frames.size(); ++f) {
      if (!recording_.Usable(f, from) || !recording_.Usable(f, to)) continue;
      const TwoViewEnds two = TriangulateEnds(a, from, b, to, f, observations);
      if (!std::isfinite(two.best_error) || !(two.second_error >= 3.0 * two.best_error + 1.0)) continue;
      const std::array<Vec3d, 2>& best_ends = two.ends;
      const int best_pairing = two.pairing;
      lengths.push_back(glm::length(best_ends[0] - best_ends[1]));
      const uint32_t first = static_cast<uint32_t>(pair.points.size());
      for (int end = 0; end < 2; ++end) {
        pair.points.push_back(best_ends[end]);
        pair.observations.push_back({0, first + end, recording_.frames[f].blobs_px[from][end]});
        pair.observations.push_back(
            {1, first + end, recording_.frames[f].blobs_px[to][best_pairing == 0 ? end : 1 - end]});
      }
    }
    if (lengths.size() < static_cast<size_t>(options_.min_shared_frames)) return FailPair(from, to);
    std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
    const double scale = recording_.wand_length_mm / lengths[lengths.size() / 2];
    // The pair adjusted on its own with the wand's length (camera `from` held): an accurate
    // edge, so that the poses composed round a ring close on themselves well enough for the
    // whole adjustment to close the loop.
    to_from_from.translation *= scale;
    b.cam_from_world = to_from_from;
    pair.cameras = {a, b};
    for (Vec3d& p : pair.points) p *= scale;
    for (uint32_t i = 0; i + 1 < pair.points.size(); i += 2) pair.lengths.push_back({i, i + 1, recording_.wand_length_mm});
    BundleAdjustmentOptions adjust;
    adjust.fixed_camera = 0;
    adjust.max_iterations = 50;
    BundleAdjust(pair, adjust);
    to_from_from = pair.cameras[1].cam_from_world;
    result_.cameras[to].cam_from_world = to_from_from * result_.cameras[from].cam_from_world;
    result_.posed[to] = true;
    PairEnds(to, 4.0 * options_.end_threshold_px);
    TriangulateFrames();
    return true;
  }

  bool InitialPair() {
    const size_t n = recording_.num_cameras();
    size_t best_i = 0, best_j = 1, best_count = 0;
    for (size_t i = 0; i < n; ++i) {
      for (size_t j = i + 1; j < n; ++j) {
        size_t count = 0;
        for (size_t f = 0; f < recording_.frames.size(); ++f) count += recording_.Usable(f, i) && recording_.Usable(f, j);
        if (count > best_count) {
          best_count = count;
          best_i = i;
          best_j = j;
        }
      }
    }
    if (best_count < static_cast<size_t>(options_.min_shared_frames)) {
      result_.reasons.push_back(StrCat("no two cameras saw the wand together in ", options_.min_shared_frames,
                                       " frames (best: ", recording_.camera_names[best_i], " and ",
                                       recording_.camera_names[best_j], ", ", best_count,
                                       " frames): wave the wand where the cameras' views overlap"));
      return false;
    }
    Rigid3 j_from_i;
    if (ends_ == 2) {
      // Pair the ends by the epipolar geometry of the centres, then estimate again from the ends.
      if (!PairPose(best_i, best_j, j_from_i)) return FailPair(best_i, best_j);
    } else {
      const double focal = MeanFocal(recording_.intrinsics[best_i], recording_.intrinsics[best_j]);
      std::vector<cv::Point2d> a, b;
      for (size_t f = 0; f < recording_.frames.size(); ++f) {
        if (!recording_.Usable(f, best_i) || !recording_.Usable(f, best_j)) continue;
        const Vec2d ca = Centre(normalized_[f][best_i]), cb = Centre(normalized_[f][best_j]);
        a.emplace_back(ca.x, ca.y);
        b.emplace_back(cb.x, cb.y);
      }
      cv::Matx33d essential;
      if (!RelativePose(a, b, options_.end_threshold_px / focal, essential, j_from_i)) return FailPair(best_i, best_j);
    }
    result_.reference = best_i;
    result_.cameras[best_i].cam_from_world = Rigid3{};
    result_.cameras[best_j].cam_from_world = j_from_i;
    result_.posed[best_i] = result_.posed[best_j] = true;
    TriangulateFrames();
    // Scale: the wand's median length, or the nominal baseline for a single marker.
    double scale = options_.nominal_baseline_mm;  // translation from recoverPose has unit length
    if (ends_ == 2) {
      std::vector<double> lengths;
      for (const auto& e : tri_.ends)
        if (std::isfinite(e[0].x) && std::isfinite(e[1].x)) lengths.push_back(glm::length(e[0] - e[1]));
      if (lengths.size() < static_cast<size_t>(options_.min_shared_frames)) return FailPair(best_i, best_j);
      std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
      scale = recording_.wand_length_mm / lengths[lengths.size() / 2];
    }
    result_.cameras[best_j].cam_from_world.translation *= scale;
    for (auto& e : tri_.ends) {
      e[0] *= scale;
      e[1] *= scale;
    }
    return true;
  }

  bool FailPair(size_t i, size_t j) {
    result_.reasons.push_back(StrCat("the relative pose of ", recording_.camera_names[i], " and ",
                                     recording_.camera_names[j],
                                     " could not be estimated from the wand (degenerate motion or wrong intrinsics):"
                                     " wave the wand through the whole volume, not along a line or in a plane"));
    return false;
  }

  // In frames seen by posed camera c and with triangulated ends, decide which of c's blobs is
  // end 0 by reprojection; frames whose pairing is unclear stay unpaired for c.
  void PairEnds(size_t c, double max_error_px) {
    for (size_t f = 0; f < recording_.frames.size(); ++f) {
      if (!recording_.Usable(f, c)) continue;
      if (ends_ == 1) {
        tri_.end0_blob[f][c] = 0;
        continue;
      }
      // The reference for the labels: a triangulated frame, or the first posed camera seeing it.
      if (!std::isfinite(tri_.ends[f][0].x)) {
        // No 3D yet: pair against the reference camera of the initial pair via epipolar geometry later.
        tri_.end0_blob[f][c] = -1;
        continue;
      }
      const auto& blobs = recording_.frames[f].blobs_px[c];
      const Camera& camera = result_.cameras[c];
      const double straight = glm::length(camera.ProjectWorld(tri_.ends[f][0]) - blobs[0]) +
                              glm::length(camera.ProjectWorld(tri_.ends[f][1]) - blobs[1]);
      const double crossed = glm::length(camera.ProjectWorld(tri_.ends[f][0]) - blobs[1]) +
                             glm::length(camera.ProjectWorld(tri_.ends[f][1]) - blobs[0]);
      if (!(std::max(straight, crossed) >= 3.0 * std::min(straight, crossed) + 2.0) ||
          std::min(straight, crossed) > max_error_px) {
        tri_.end0_blob[f][c] = -1;
        continue;
      }
      tri_.end0_blob[f][c] = straight < crossed ? 0 : 1;
    }
  }

  // Triangulates every frame seen by >= 2 posed cameras; the first posed camera seeing a frame
  // that has no labels yet defines end 0 (initial pair: camera `reference`, paired with the
  // second by the essential matrix).
  // Frame f's ends (or marker) triangulated from cameras a (recording index ia) and b (ib) under
  // each pairing of their blobs: the best pairing, its summed RMS error and the other's (infinite
  // where a triangulation failed).
  struct TwoViewEnds {
    std::array<Vec3d, 2> ends{Vec3d(kNaN), Vec3d(kNaN)};
    int pairing = 0;
    double best_error = std::numeric_limits<double>::infinity();
    double second_error = std::numeric_limits<double>::infinity();
  };
  TwoViewEnds TriangulateEnds(const Camera& a, size_t ia, const Camera& b, size_t ib, size_t f,
                              std::vector<Observation>& observations) const {
    TwoViewEnds best;
    for (int pairing = 0; pairing < (ends_ == 2 ? 2 : 1); ++pairing) {
      std::array<Vec3d, 2> ends{Vec3d(kNaN), Vec3d(kNaN)};
      double error = 0.0;
      bool ok = true;
      for (int end = 0; end < ends_ && ok; ++end) {
        observations.clear();
        observations.push_back({&a, a.model.UndistortPixel(recording_.frames[f].blobs_px[ia][end])});
        const int blob = pairing == 0 ? end : 1 - end;
        observations.push_back({&b, b.model.UndistortPixel(recording_.frames[f].blobs_px[ib][blob])});
        const TriangulationResult t = Triangulate(observations, 2);
        ok = t.ok;
        ends[end] = t.point;
        error += t.rms_error_px;
      }
      if (!ok) continue;
      if (error < best.best_error) {
        best.second_error = best.best_error;
        best.best_error = error;
        best.ends = ends;
        best.pairing = pairing;
      } else {
        best.second_error = std::min(best.second_error, error);
      }
    }
    return best;
  }

  void TriangulateFrames() {
    std::vector<Observation> observations;
    for (size_t f = 0; f < recording_.frames.size(); ++f) {
      if (std::isfinite(tri_.ends[f][0].x)) continue;
      std::vector<size_t> seen;
      for (size_t c = 0; c < result_.posed.size(); ++c)
        if (result_.posed[c] && recording_.Usable(f, c)) seen.push_back(c);
      if (seen.size() < 2) continue;
      // Pick end pairing for the two first cameras by the smaller triangulation error.
      const size_t c0 = seen[0];
      tri_.end0_blob[f][c0] = 0;
      const TwoViewEnds two =
          TriangulateEnds(result_.cameras[c0], c0, result_.cameras[seen[1]], seen[1], f, observations);
      if (!std::isfinite(two.best_error)) continue;
      if (ends_ == 2 && !(two.second_error >= 3.0 * two.best_error + 1.0)) continue;  // ambiguous
      tri_.ends[f] = two.ends;
      tri_.end0_blob[f][seen[1]] = two.pairing;
    }
  }

  int NextCamera() const {
    int best = -1;
    size_t best_count = 0;
    for (size_t c = 0; c < result_.posed.size(); ++c) {
      if (result_.posed[c]) continue;
      const size_t count = SharedWithPosed(c);
      if (count > best_count) {
        best_count = count;
        best = static_cast<int>(c);
      }
    }
    return best_count >= static_cast<size_t>(options_.min_shared_frames) ? best : -1;
  }

  bool AddCamera(size_t c) {
    const CameraModel& model = recording_.intrinsics[c];
    const double focal = 0.5 * (model.fx + model.fy);
    std::vector<cv::Point3d> object;
    std::vector<cv::Point2d> image;
    for (size_t f = 0; f < recording_.frames.size(); ++f) {
      if (!recording_.Usable(f, c) || !std::isfinite(tri_.ends[f][0].x)) continue;
      const Vec3d centre = ends_ == 2 ? 0.5 * (tri_.ends[f][0] + tri_.ends[f][1]) : tri_.ends[f][0];
      const Vec2d n = Centre(normalized_[f][c]);
      object.emplace_back(centre.x, centre.y, centre.z);
      image.emplace_back(n.x, n.y);
    }
    cv::Mat rvec, tvec;
    const double threshold = (ends_ == 2 ? options_.centre_threshold_px : options_.end_threshold_px) / focal;
    bool ok = cv::solvePnPRansac(object, image, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvec, tvec, false, 500,
                                 static_cast<float>(threshold), 0.9999, cv::noArray(), cv::SOLVEPNP_EPNP);
    if (!ok) return FailCamera(c);
    cv::Mat rotation;
    cv::Rodrigues(rvec, rotation);
    result_.cameras[c].cam_from_world = RigidFromCv(rotation, tvec);
    if (ends_ == 2) {
      // Pair the ends by reprojection, then refine the pose on both ends.
      PairEnds(c, 4.0 * options_.centre_threshold_px);
      object.clear();
      image.clear();
      for (size_t f = 0; f < recording_.frames.size(); ++f) {
        const int end0 = tri_.end0_blob[f][c];
        if (end0 < 0 || !std::isfinite(tri_.ends[f][0].x)) continue;
        for (int end = 0; end < 2; ++end) {
          const Vec3d& p = tri_.ends[f][end];
          const Vec2d& n = normalized_[f][c][end == 0 ? end0 : 1 - end0];
          object.emplace_back(p.x, p.y, p.z);
          image.emplace_back(n.x, n.y);
        }
      }
      if (object.size() < 12) return FailCamera(c);
      ok = cv::solvePnPRansac(object, image, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvec, tvec, true, 500,
                              static_cast<float>(options_.end_threshold_px / focal), 0.9999, cv::noArray(),
                              cv::SOLVEPNP_ITERATIVE);
      if (!ok) return FailCamera(c);
      cv::Rodrigues(rvec, rotation);
      result_.cameras[c].cam_from_world = RigidFromCv(rotation, tvec);
    }
    result_.posed[c] = true;
    PairEnds(c, 4.0 * options_.end_threshold_px);
    TriangulateFrames();
    return true;
  }

  bool FailCamera(size_t c) {
    result_.reasons.push_back(StrCat("the pose of ", recording_.camera_names[c],
                                     " could not be found from the frames it shares with the placed cameras: check "
                                     "its intrinsics and wave the wand through more of its view"));
    return false;
  }

  const WandRecording& recording_;
  const ExtrinsicsInitializationOptions& options_;
  NormalizedBlobs normalized_;
  int ends_;
  Triangulated tri_;
  InitialExtrinsics result_;
};

}  // namespace

InitialExtrinsics InitializeExtrinsics(const WandRecording& recording, const ExtrinsicsInitializationOptions& options) {
  recording.Check();
  IRMOCAP_THROW_CHECK(options.min_shared_frames >= 8) << "min_shared_frames must be >= 8";
  return Initializer(recording, options).Run();
}

}  // namespace irmocap
