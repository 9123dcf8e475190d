#include "irmocap/calibrate/pose_refinement.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "irmocap/reconstruct/triangulate.h"
#include "irmocap/source/replay_source.h"
#include "irmocap/util/check.h"

namespace irmocap {
namespace {

// Every frame's blobs (distorted and ideal pixels) and time.
struct TakeBlobs {
  std::vector<int64_t> t_ns;
  std::vector<std::vector<std::vector<Vec2d>>> pixel, ideal;  // [frame][camera][blob]
};

std::string NamesOf(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "'" : ", '") + n + "'";
  return out;
}

// `rig`'s cameras in the session's order; every camera of each must be in the other.
Rig MatchRig(const Rig& rig, const Rig& session_rig, const std::filesystem::path& session) {
  std::vector<Camera> ordered;
  for (const Camera& recorded : session_rig.cameras()) {
    const auto index = rig.IndexOf(recorded.name);
    if (!index.has_value())
      IRMOCAP_THROW(FileError) << "the rig has no camera '" << recorded.name << "' but " << session.string()
                               << " recorded it (rig cameras: "
        << NamesOf(rig.Names()) << "): give the rig this session was recorded with";
    const Camera& camera = rig[*index];
    if (camera.model.width != recorded.model.width || camera.model.height != recorded.model.height)
      IRMOCAP_THROW(FileError) << "the rig's camera '" << recorded.name << "' is " << camera.model.width << "x"
                               << camera.model.height
        << " but " << session.string() << " recorded " << recorded.model.width << "x" << recorded.model.height
        << " images: give the rig this session was recorded with";
    ordered.push_back(camera);
  }
  for (const std::string& name : rig.Names()) {
    if (!session_rig.IndexOf(name).has_value())
      IRMOCAP_THROW(FileError) << "the rig's camera '" << name << "' is not in " << session.string() << " (it recorded "
        << NamesOf(session_rig.Names()) << "): give the rig this session was recorded with";
  }
  return Rig(std::move(ordered));
}

TakeBlobs ReadTake(ReplaySource& source, const std::filesystem::path& session, const Rig& rig,
                   const BlobDetectorOptions& detector_options, const ProgressCallback& progress) {
  TakeBlobs take;
  std::vector<BlobDetector> detectors(rig.size(), BlobDetector(detector_options));
  for (size_t c = 0; c < rig.size(); ++c) detectors[c].set_mask(rig[c].mask);
  std::vector<Marker2D> markers;
  source.Start();
  ForEachFrameSet(source, session, [&](const FrameSet& set) {
    std::vector<std::vector<Vec2d>> pixel(rig.size()), ideal(rig.size());
    int64_t t_ns = static_cast<int64_t>(take.t_ns.size());
    bool timed = false;
    for (size_t c = 0; c < set.frames.size() && c < rig.size(); ++c) {
      const Frame& f = set.frames[c];
      if (!f.valid) continue;
      if (!timed) t_ns = f.timestamp_ns;
      timed = true;
      detectors[c].Detect(f.image, &rig[c].model, &markers);
      for (const Marker2D& m : markers) {
        if (m.merged || m.uncertainty_px > 0.0) continue;  // no marker's own centre
        pixel[c].push_back(m.pixel);
        ideal[c].push_back(m.undistorted);
      }
    }
    take.t_ns.push_back(t_ns);
    take.pixel.push_back(std::move(pixel));
    take.ideal.push_back(std::move(ideal));
  }, progress);
  source.Stop();
  return take;
}

// The drift monitor over the take: the cameras it names, and the frame it names the last one.
std::vector<size_t> MovedCameras(const TakeBlobs& take, const Rig& rig, const PoseRefinementOptions& options,
                                 uint64_t* from_frame) {
  Reconstructor reconstructor(rig, options.reconstructor);
  CameraDriftMonitor monitor(rig, options.drift);
  Reconstruction reconstruction;
  std::vector<size_t> moved;
  for (size_t f = 0; f < take.ideal.size(); ++f) {
    reconstructor.Reconstruct(take.ideal[f], &reconstruction);
    const DriftFinding finding = monitor.AddFrame(take.t_ns[f], reconstruction, take.ideal[f]);
    if (finding.camera >= 0) {
      moved.push_back(static_cast<size_t>(finding.camera));
      *from_frame = f;
    }
  }
  std::sort(moved.begin(), moved.end());
  return moved;
}

// A marker of the fixed cameras: where they put it, and their views (full-rig camera, pixel).
struct FixedMarker {
  size_t frame;
  Vec3d position;
  std::vector<std::pair<uint32_t, Vec2d>> views;
};

// The index of the blob of `blobs` nearest `predicted`, if within `radius_px` and no other blob
// is within twice its distance (else -1).
int UniqueNearest(const std::vector<Vec2d>& blobs, const Vec2d& predicted, double radius_px) {
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity(), second_d = best_d;
  for (size_t i = 0; i < blobs.size(); ++i) {
    const double d = glm::length(blobs[i] - predicted);
    if (d < best_d) {
      second_d = best_d;
      best_d = d;
      best = static_cast<int>(i);
    } else if (d < second_d) {
      second_d = d;
    }
  }
  if (best < 0 || !(best_d <= radius_px) || second_d < 2.0 * best_d) return -1;
  return best;
}

// The bundle problem: the fixed markers with their fixed views, and each moved camera's blob
// matched to their projections in its current pose.
BundleProblem BuildProblem(const std::vector<FixedMarker>& markers, const TakeBlobs& take, const Rig& rig,
                           const std::vector<size_t>& moved, double radius_px) {
  BundleProblem problem;
  problem.cameras = rig.cameras();
  std::vector<int> users;
  for (size_t first = 0; first < markers.size();) {
    const size_t frame = markers[first].frame;
    size_t last = first;
    while (last < markers.size() && markers[last].frame == frame) ++last;
    // Per moved camera: which blob each marker of this frame matches (a blob two markers match counts for neither).
    std::vector<std::vector<int>> match(moved.size(), std::vector<int>(last - first, -1));
    for (size_t k = 0; k < moved.size(); ++k) {
      const Camera& camera = rig[moved[k]];
      const auto& blobs = take.pixel[frame][moved[k]];
      users.assign(blobs.size(), 0);
      for (size_t i = first; i < last; ++i) {
        if (camera.DepthOf(markers[i].position) <= 0.0) continue;
        const int b = UniqueNearest(blobs, camera.ProjectWorld(markers[i].position), radius_px);
        match[k][i - first] = b;
        if (b >= 0) ++users[static_cast<size_t>(b)];
      }
      for (int& b : match[k])
        if (b >= 0 && users[static_cast<size_t>(b)] > 1) b = -1;
    }
    for (size_t i = first; i < last; ++i) {
      const auto point = static_cast<uint32_t>(problem.points.size());
      problem.points.push_back(markers[i].position);
      for (const auto& [camera, pixel] : markers[i].views) problem.observations.push_back({camera, point, pixel});
      for (size_t k = 0; k < moved.size(); ++k) {
        const int b = match[k][i - first];
        if (b >= 0)
          problem.observations.push_back(
              {static_cast<uint32_t>(moved[k]), point, take.pixel[frame][moved[k]][static_cast<size_t>(b)]});
      }
    }
    first = last;
  }
  return problem;
}

// RMS reprojection error (distorted px) and count of camera `camera`'s observations.
std::pair<double, size_t> CameraRms(const BundleProblem& problem, uint32_t camera) {
  const std::vector<double> errors = ReprojectionErrors(problem);
  double sum = 0.0;
  size_t n = 0;
  for (size_t i = 0; i < errors.size(); ++i) {
    if (problem.observations[i].camera != camera || !std::isfinite(errors[i])) continue;
    sum += errors[i] * errors[i];
    ++n;
  }
  return {n > 0 ? std::sqrt(sum / static_cast<double>(n)) : 0.0, n};
}

}  // namespace

void PoseRefinementOptions::Check() const {
  detector.Check();
  reconstructor.Check();
  drift.Check();
  IRMOCAP_THROW_CHECK(search_px > 0.0 && rematch_px > 0.0)
      << "PoseRefinementOptions: search_px and rematch_px must be positive";
  IRMOCAP_THROW_CHECK(max_points >= 100) << "PoseRefinementOptions.max_points must be at least 100";
  IRMOCAP_THROW_CHECK(huber_px > 0.0) << "PoseRefinementOptions.huber_px must be positive";
}

PoseRefinementResult RefineCameraPoses(const std::filesystem::path& session, const Rig& input_rig,
                                       const PoseRefinementOptions& options, const ProgressCallback& progress) {
  options.Check();
  ReplaySource source(session);
  source.Open();
  const Rig rig = MatchRig(input_rig, source.SessionRig(), session);
  IRMOCAP_THROW_CHECK(rig.size() >= 3)
      << "the rig has " << rig.size() << " camera" << (rig.size() == 1 ? "" : "s")
      << ": a moved camera's pose comes back from an ordinary take only when two or more cameras stayed in place "
         "(they hold the world and its scale); calibrate again with the wand (irmocap calibrate wand)";
  std::vector<size_t> moved;
  for (const std::string& name : options.cameras) {  // before the take is read
    const auto index = rig.IndexOf(name);
    IRMOCAP_THROW_CHECK(index.has_value())
        << "there is no camera '" << name << "' to re-estimate (the rig's cameras: " << NamesOf(rig.Names()) << ")";
    if (std::find(moved.begin(), moved.end(), *index) == moved.end()) moved.push_back(*index);
  }
  std::sort(moved.begin(), moved.end());
  IRMOCAP_THROW_CHECK(moved.size() + 2 <= rig.size())
      << "only " << rig.size() - moved.size() << " camera" << (rig.size() - moved.size() == 1 ? "" : "s")
      << " would stay fixed: two or more must (they hold the world and its scale); calibrate again with the wand";
  const TakeBlobs take = ReadTake(source, session, rig, options.detector, progress);
  source.Close();

  PoseRefinementResult result;
  result.frames = take.t_ns.size();
  uint64_t from_frame = 0;
  if (options.cameras.empty()) {
    moved = MovedCameras(take, rig, options, &from_frame);
    IRMOCAP_THROW_CHECK(!moved.empty())
        << "no camera moved during " << session.string()
        << ": every camera's markers agree with the others' as in the take's first seconds; if a camera moved before "
           "the take began, name it (--camera NAME)";
    result.named_by_drift = true;
  }
  std::vector<size_t> fixed;
  for (size_t c = 0; c < rig.size(); ++c)
    if (std::find(moved.begin(), moved.end(), c) == moved.end()) fixed.push_back(c);
  IRMOCAP_THROW_CHECK(fixed.size() >= 2)
      << "only " << fixed.size() << " camera" << (fixed.size() == 1 ? "" : "s")
      << " would stay fixed: two or more must (they hold the world and its scale); calibrate again with the wand";
  result.from_frame = from_frame;
  result.from_s =
      from_frame < take.t_ns.size() ? static_cast<double>(take.t_ns[from_frame] - take.t_ns[0]) * 1e-9 : 0.0;

  // The markers the fixed cameras reconstruct (confirmed, >= 2 views), frames from from_frame on.
  std::vector<Camera> fixed_cameras;
  for (size_t c : fixed) fixed_cameras.push_back(rig[c]);
  Reconstructor reconstructor(Rig(fixed_cameras), options.reconstructor);
  Reconstruction reconstruction;
  std::vector<std::vector<Vec2d>> points(fixed.size());
  std::vector<FixedMarker> markers;
  for (size_t f = from_frame; f < take.ideal.size(); ++f) {
    for (size_t k = 0; k < fixed.size(); ++k) points[k] = take.ideal[f][fixed[k]];
    reconstructor.Reconstruct(points, &reconstruction);
    for (const Marker3D& marker : reconstruction.markers) {
      if (marker.status != MarkerStatus::kConfirmed || marker.num_views < 2) continue;
      FixedMarker m{f, marker.position, {}};
      for (const MarkerView& view : reconstruction.ViewsOf(marker))
        m.views.emplace_back(static_cast<uint32_t>(fixed[view.camera]), take.pixel[f][fixed[view.camera]][view.index]);
      markers.push_back(std::move(m));
    }
  }
  if (markers.size() > options.max_points) {  // whole frames, taken evenly
    const size_t stride = (markers.size() + options.max_points - 1) / options.max_points;
    std::vector<FixedMarker> kept;
    for (FixedMarker& m : markers)
      if ((m.frame - from_frame) % stride == 0) kept.push_back(std::move(m));
    markers = std::move(kept);
  }
  IRMOCAP_THROW_CHECK(!markers.empty())
      << session.string() << ": no frame" << (from_frame > 0 ? " after the move" : "")
      << " has markers that two of the cameras that stayed in place see: nothing to re-estimate from (record a take "
         "with markers moving through the volume)";

  BundleAdjustmentOptions adjustment;
  adjustment.fixed_camera = static_cast<int>(fixed[0]);
  for (size_t k = 1; k < fixed.size(); ++k) adjustment.also_fixed_cameras.push_back(static_cast<int>(fixed[k]));
  adjustment.huber_px = options.huber_px;
  Rig current = rig;
  BundleProblem problem;
  std::vector<std::pair<double, size_t>> before(moved.size());
  for (int round = 0; round < 2; ++round) {  // a wide match first, then a tight one from the new pose
    problem = BuildProblem(markers, take, current, moved, round == 0 ? options.search_px : options.rematch_px);
    for (size_t k = 0; k < moved.size(); ++k) {
      const auto [rms, n] = CameraRms(problem, static_cast<uint32_t>(moved[k]));
      if (round == 0) before[k] = {rms, n};
      IRMOCAP_THROW_CHECK(n >= 20)
          << "camera '" << rig[moved[k]].name << "': only " << n << " of its blobs match the markers the other cameras "
          << "see: it moved too far to be found again (more than ~" << options.search_px
          << " px in its image) or sees too few markers; calibrate again with the wand";
    }
    result.adjustment = BundleAdjust(problem, adjustment);
    for (size_t c : moved) current[c].cam_from_world = problem.cameras[c].cam_from_world;
  }
  // The input rig (its order, its other cameras untouched) with the new poses.
  result.rig = input_rig;
  for (size_t k = 0; k < moved.size(); ++k) {
    const Camera& after = problem.cameras[moved[k]];
    const size_t index = *input_rig.IndexOf(after.name);
    RefinedCamera refined;
    refined.name = after.name;
    refined.before = rig[moved[k]].cam_from_world;
    refined.after = after.cam_from_world;
    refined.moved_mm = glm::length(after.CenterInWorld() - rig[moved[k]].CenterInWorld());
    refined.turned_deg =
        RotationAngleDeg(glm::transpose(rig[moved[k]].cam_from_world.rotation) * after.cam_from_world.rotation);
    const auto [rms_after, n_after] = CameraRms(problem, static_cast<uint32_t>(moved[k]));
    refined.observations = n_after;
    refined.rms_before_px = before[k].first;
    refined.rms_after_px = rms_after;
    result.rig[index].cam_from_world = after.cam_from_world;
    result.cameras.push_back(refined);
  }
  result.points = problem.points.size();
  std::vector<bool> used(take.t_ns.size(), false);
  for (const FixedMarker& m : markers) used[m.frame] = true;
  result.frames_used = static_cast<uint64_t>(std::count(used.begin(), used.end(), true));
  return result;
}

}  // namespace irmocap
