#include "irmocap/reconstruct/camera_drift.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "irmocap/reconstruct/triangulate.h"

namespace irmocap {

void CameraDriftOptions::Check() const {
  auto fail = [](const char* message) { throw std::invalid_argument(std::string("CameraDriftOptions: ") + message); };
  if (!(block_s > 0.0)) fail("block_s must be positive");
  if (window_blocks < 1 || window_blocks > 64) fail("window_blocks must be 1-64");
  if (baseline_blocks < 2 || baseline_blocks > 256) fail("baseline_blocks must be 2-256");
  if (!(significance > 0.0)) fail("significance must be positive");
  if (min_block_samples < 3) fail("min_block_samples must be at least 3");
  if (max_markers_per_frame < 0) fail("max_markers_per_frame must not be negative (0: all)");
  if (!(gate_px > 0.0)) fail("gate_px must be positive");
}

const char* ToString(DriftState state) {
  switch (state) {
    case DriftState::kUntested: return "untested";
    case DriftState::kLearning: return "learning";
    case DriftState::kSteady: return "steady";
    case DriftState::kDrifted: return "drifted";
  }
  return "?";
}

void CameraDriftMonitor::Sums::Clear() {
  for (auto& row : ata)
    for (double& v : row) v = 0.0;
  for (double& v : atr) v = 0.0;
  rr = 0.0;
  n = 0;
  rest_sq = 0.0;
  rest_sq2 = 0.0;
}

void CameraDriftMonitor::Sums::Add(const Vec2d& d, const Vec2d& r, double rest_ms) {
  rest_sq += rest_ms;
  rest_sq2 += rest_ms * rest_ms;
  // The two rows of the design matrix: r_x = t_x + a d_x - b d_y, r_y = t_y + a d_y + b d_x.
  const double row_x[4] = {1.0, 0.0, d.x, -d.y};
  const double row_y[4] = {0.0, 1.0, d.y, d.x};
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) ata[i][j] += row_x[i] * row_x[j] + row_y[i] * row_y[j];
    atr[i] += row_x[i] * r.x + row_y[i] * r.y;
  }
  rr += r.x * r.x + r.y * r.y;
  ++n;
}

void CameraDriftMonitor::Sums::Accumulate(const Sums& other) {
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) ata[i][j] += other.ata[i][j];
    atr[i] += other.atr[i];
  }
  rr += other.rr;
  n += other.n;
  rest_sq += other.rest_sq;
  rest_sq2 += other.rest_sq2;
}

// Least squares with a tiny ridge (markers all on one line of the image, or a pair whose
// residuals are all along one direction, leave a parameter undetermined: it stays near 0 with
// a huge variance). variance[j]: the white-noise variance of parameter j.
bool CameraDriftMonitor::Solve(const Sums& sums, Params* params, double* variance) {
  if (sums.n < 3) return false;
  double m[4][8];
  const double trace = sums.ata[0][0] + sums.ata[1][1] + sums.ata[2][2] + sums.ata[3][3];
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) m[i][j] = sums.ata[i][j] + (i == j ? 1e-9 * trace : 0.0);
    for (int j = 0; j < 4; ++j) m[i][4 + j] = i == j ? 1.0 : 0.0;
  }
  for (int col = 0; col < 4; ++col) {  // Gauss-Jordan with partial pivoting: the inverse
    int pivot = col;
    for (int r = col + 1; r < 4; ++r)
      if (std::abs(m[r][col]) > std::abs(m[pivot][col])) pivot = r;
    if (!(std::abs(m[pivot][col]) > 0.0)) return false;
    if (pivot != col)
      for (int j = 0; j < 8; ++j) std::swap(m[pivot][j], m[col][j]);
    const double inv = 1.0 / m[col][col];
    for (int j = 0; j < 8; ++j) m[col][j] *= inv;
    for (int r = 0; r < 4; ++r) {
      if (r == col) continue;
      const double f = m[r][col];
      for (int j = 0; j < 8; ++j) m[r][j] -= f * m[col][j];
    }
  }
  double fit = 0.0;
  for (int i = 0; i < 4; ++i) {
    double p = 0.0;
    for (int j = 0; j < 4; ++j) p += m[i][4 + j] * sums.atr[j];
    params->p[i] = p;
    fit += p * sums.atr[i];
  }
  const double dof = std::max(1.0, 2.0 * static_cast<double>(sums.n) - 4.0);
  const double sigma2 = std::max(0.0, sums.rr - fit) / dof;
  for (int i = 0; i < 4; ++i) variance[i] = sigma2 * m[i][4 + i];
  return true;
}

CameraDriftMonitor::CameraDriftMonitor(Rig rig, CameraDriftOptions options) : rig_(std::move(rig)), options_(options) {
  options_.Check();
  if (rig_.size() < 2) throw std::invalid_argument("camera drift needs a rig with at least 2 cameras");
  watches_.resize(rig_.size());
  for (Watch& watch : watches_) InitWatch(watch);
  InitWatch(pair_watch_);
  for (size_t c = 0; c < rig_.size(); ++c) {
    const CameraModel& m = rig_[c].model;
    watches_[c].corner = std::hypot(0.5 * m.width / m.fx, 0.5 * m.height / m.fy);
  }
  pair_watch_.corner = watches_[1].corner;
  status_.cameras.resize(rig_.size());
  status_.pair_only = rig_.size() == 2;
  observations_.reserve(rig_.size());
  Reset();
}

void CameraDriftMonitor::InitWatch(Watch& watch) const {
  watch.window.resize(static_cast<size_t>(options_.window_blocks));
  watch.baseline_blocks.resize(static_cast<size_t>(options_.baseline_blocks));
  watch.baseline_rest.resize(static_cast<size_t>(options_.baseline_blocks));
}

void CameraDriftMonitor::ResetWatch(Watch& watch, CameraDriftStatus& status) const {
  watch.block.Clear();
  watch.window_count = watch.window_next = 0;
  watch.baseline_sums.Clear();
  watch.baseline_count = 0;
  watch.ready = false;
  status = CameraDriftStatus{};
}

void CameraDriftMonitor::Reset() {
  for (size_t c = 0; c < watches_.size(); ++c) ResetWatch(watches_[c], status_.cameras[c]);
  ResetWatch(pair_watch_, status_.pair);
  status_.inconsistent = false;
  status_.inconsistent_at_ns = -1;
  has_block_ = false;
  next_marker_ = 0;
  unattributed_blocks_ = 0;
}

void CameraDriftMonitor::AddResidual(Watch& watch, CameraDriftStatus& status, size_t camera, const Vec2d& observed_px,
                                     const Vec3d& point_in_world, double rest_ms) const {
  const Camera& cam = rig_[camera];
  const Vec3d q = cam.cam_from_world * point_in_world;
  if (!(q.z > 0.0)) return;
  const CameraModel& m = cam.model;
  const Vec2d projected(m.fx * q.x / q.z + m.cx, m.fy * q.y / q.z + m.cy);
  const Vec2d r = observed_px - projected;
  if (!(glm::length(r) <= options_.gate_px)) return;
  const Vec2d d((observed_px.x - m.cx) / m.fx, (observed_px.y - m.cy) / m.fy);
  watch.block.Add(d, r, rest_ms);
  ++status.samples;
}

void CameraDriftMonitor::AddLeaveOneOut(std::span<const MarkerView> views,
                                        std::span<const std::vector<Vec2d>> points_px) {
  for (const MarkerView& left_out : views) {
    observations_.clear();
    for (const MarkerView& view : views) {
      if (&view == &left_out || status_.cameras[view.camera].state == DriftState::kDrifted) continue;
      observations_.push_back({&rig_[view.camera], points_px[view.camera][view.index], 0.0});
    }
    if (observations_.size() < 2) continue;
    const TriangulationResult point = Triangulate(observations_, 1);
    if (!point.ok) continue;
    AddResidual(watches_[left_out.camera], status_.cameras[left_out.camera], left_out.camera,
                points_px[left_out.camera][left_out.index], point.point, point.rms_error_px * point.rms_error_px);
  }
}

void CameraDriftMonitor::AddPair(const Marker3D& marker, std::span<const MarkerView> views,
                                 std::span<const std::vector<Vec2d>> points_px) {
  for (const MarkerView& view : views) {
    if (view.camera != 1) continue;
    AddResidual(pair_watch_, status_.pair, 1, points_px[1][view.index], marker.position, 0.0);
  }
}

DriftFinding CameraDriftMonitor::AddFrame(int64_t t_ns, const Reconstruction& reconstruction,
                                          std::span<const std::vector<Vec2d>> points_px) {
  DriftFinding finding;
  if (!has_block_) {
    has_block_ = true;
    block_start_ns_ = t_ns;
  } else if (t_ns < block_start_ns_) {  // time went back (a replay started again): start over
    Reset();
    has_block_ = true;
    block_start_ns_ = t_ns;
  } else if (static_cast<double>(t_ns - block_start_ns_) >= options_.block_s * 1e9) {
    finding = CloseBlock(t_ns);
    block_start_ns_ = t_ns;
  }
  const size_t count = reconstruction.markers.size();
  const size_t limit = options_.max_markers_per_frame > 0 ? static_cast<size_t>(options_.max_markers_per_frame) : count;
  size_t watched = 0, m = 0;
  const size_t start = count > 0 ? next_marker_ % count : 0;
  for (; m < count && watched < limit; ++m) {
    const Marker3D& marker = reconstruction.markers[(start + m) % count];
    if (marker.status != MarkerStatus::kConfirmed) continue;
    const auto views = reconstruction.ViewsOf(marker);
    bool usable = true;
    for (const MarkerView& view : views) {
      usable &= view.camera < points_px.size() && view.index < points_px[view.camera].size() &&
                std::isfinite(points_px[view.camera][view.index].x);
    }
    if (!usable) continue;
    if (status_.pair_only) {
      if (views.size() != 2) continue;
      AddPair(marker, views, points_px);
    } else {
      if (views.size() < 3) continue;
      AddLeaveOneOut(views, points_px);
    }
    ++watched;
  }
  next_marker_ = start + m;  // the next frame starts where this one stopped
  return finding;
}

bool CameraDriftMonitor::CloseWatch(Watch& watch, CameraDriftStatus& status) const {
  watch.compared = false;
  Sums block = watch.block;
  watch.block.Clear();
  if (block.n < static_cast<uint64_t>(options_.min_block_samples)) return false;
  Params block_params;
  double block_variance[4];
  if (!Solve(block, &block_params, block_variance)) return false;
  if (!watch.ready) {  // still learning the baseline
    watch.baseline_sums.Accumulate(block);
    watch.baseline_blocks[static_cast<size_t>(watch.baseline_count)] = block_params;
    watch.baseline_rest[static_cast<size_t>(watch.baseline_count)] = block.rest_sq / static_cast<double>(block.n);
    ++watch.baseline_count;
    status.state = DriftState::kLearning;
    if (watch.baseline_count < options_.baseline_blocks) return false;
    double baseline_variance[4];
    if (!Solve(watch.baseline_sums, &watch.baseline, baseline_variance)) return false;
    // One block's variance: the blocks' spread about the baseline, and never below what the
    // residuals' own noise gives a block of average size.
    const double blocks = static_cast<double>(options_.baseline_blocks);
    for (int j = 0; j < 4; ++j) {
      double spread = 0.0;
      for (int k = 0; k < options_.baseline_blocks; ++k) {
        const double e = watch.baseline_blocks[static_cast<size_t>(k)].p[j] - watch.baseline.p[j];
        spread += e * e;
      }
      spread /= blocks - 1.0;
      watch.baseline_variance[j] = std::max(spread, baseline_variance[j] * blocks);
    }
    watch.baseline_rest_ms = watch.baseline_sums.rest_sq / static_cast<double>(watch.baseline_sums.n);
    double rest_spread = 0.0;
    for (int k = 0; k < options_.baseline_blocks; ++k) {
      const double e = watch.baseline_rest[static_cast<size_t>(k)] - watch.baseline_rest_ms;
      rest_spread += e * e;
    }
    watch.baseline_rest_variance = rest_spread / (blocks - 1.0);
    watch.ready = true;
    status.baseline_rms_px = std::sqrt(watch.baseline_sums.rr / (2.0 * static_cast<double>(watch.baseline_sums.n)));
    if (status.state != DriftState::kDrifted) status.state = DriftState::kSteady;
    return false;
  }
  watch.window[static_cast<size_t>(watch.window_next)] = block;
  watch.window_next = (watch.window_next + 1) % options_.window_blocks;
  watch.window_count = std::min(watch.window_count + 1, options_.window_blocks);
  if (watch.window_count < options_.window_blocks) return false;
  Sums window;
  window.Clear();
  for (const Sums& s : watch.window) window.Accumulate(s);
  Params params;
  double variance[4];
  if (!Solve(window, &params, variance)) return false;
  const double k = static_cast<double>(options_.window_blocks), n = static_cast<double>(options_.baseline_blocks);
  // A change counts when it is both significant (standard errors) and large: it moves the
  // camera's points (at the image corner, for scale and roll) by more than one residual's own
  // RMS in the baseline. The second keeps the slow changes of what the markers are (nearer,
  // elsewhere in the image: a sphere's image centre is not its centre's image) from naming anyone.
  double z = 0.0;
  for (int j = 0; j < 4; ++j) {
    // The window's own noise counts too: markers bunched in one part of the image determine
    // scale and roll (and their trade with the shift) worse than the baseline's did.
    const double standard_error =
        std::sqrt(std::max(watch.baseline_variance[j] / k, variance[j]) + watch.baseline_variance[j] / n);
    const double change = std::abs(params.p[j] - watch.baseline.p[j]);
    const double change_px = j < 2 ? change : change * watch.corner;
    if (standard_error > 0.0 && change_px > status.baseline_rms_px) z = std::max(z, change / standard_error);
  }
  status.significance = z;
  // The rest's standard error: the baseline blocks' spread, and never below what the rest
  // residuals' own noise gives the window and the baseline.
  const double rest_ms = window.rest_sq / static_cast<double>(window.n);
  const auto noise_of_mean = [](const Sums& sums) {
    const double count = static_cast<double>(sums.n), mean = sums.rest_sq / count;
    return std::max(0.0, sums.rest_sq2 / count - mean * mean) / count;
  };
  const double rest_se = std::sqrt(std::max(watch.baseline_rest_variance / k, noise_of_mean(window)) +
                                   std::max(watch.baseline_rest_variance / n, noise_of_mean(watch.baseline_sums)));
  status.rest_significance = rest_se > 0.0 ? (rest_ms - watch.baseline_rest_ms) / rest_se : 0.0;
  status.shift_px = std::hypot(params.p[0] - watch.baseline.p[0], params.p[1] - watch.baseline.p[1]);
  status.window_rms_px = std::sqrt(window.rr / (2.0 * static_cast<double>(window.n)));
  watch.compared = true;
  return z > options_.significance;
}

DriftFinding CameraDriftMonitor::CloseBlock(int64_t t_ns) {
  DriftFinding finding;
  if (status_.pair_only) {
    if (CloseWatch(pair_watch_, status_.pair) && !status_.inconsistent) {
      status_.inconsistent = true;
      status_.inconsistent_at_ns = t_ns;
      status_.pair.state = DriftState::kDrifted;
      finding.rig_inconsistent = true;
    }
    return finding;
  }
  // The suspect whose rest (the cameras left when it is left out) agrees best, if that rest
  // agrees no significantly worse than at first (otherwise the moved camera is among the rest
  // and will show itself).
  int worst = -1;
  double cleanest_rest = std::numeric_limits<double>::infinity();  // over every camera compared this block
  for (size_t c = 0; c < watches_.size(); ++c) {
    const bool suspect = CloseWatch(watches_[c], status_.cameras[c]);
    if (watches_[c].compared && status_.cameras[c].state != DriftState::kDrifted)
      cleanest_rest = std::min(cleanest_rest, status_.cameras[c].rest_significance);
    if (!suspect || status_.cameras[c].state == DriftState::kDrifted) continue;
    if (worst < 0 ||
        status_.cameras[c].rest_significance < status_.cameras[static_cast<size_t>(worst)].rest_significance)
      worst = static_cast<int>(c);
  }
  if (worst < 0) {
    unattributed_blocks_ = 0;
    return finding;
  }
  if (status_.cameras[static_cast<size_t>(worst)].rest_significance > options_.significance) {
    // Cameras disagree but no one of them explains it. When no camera's rest agrees as at first
    // (two moved at once, a whole truss) for two windows' worth of blocks, the rig is named
    // inconsistent, no camera; while one's does, that one will show itself.
    if (cleanest_rest <= options_.significance) {
      unattributed_blocks_ = 0;
    } else if (++unattributed_blocks_ >= 2 * options_.window_blocks && !status_.inconsistent) {
      status_.inconsistent = true;
      status_.inconsistent_at_ns = t_ns;
      finding.rig_inconsistent = true;
    }
    return finding;
  }
  unattributed_blocks_ = 0;
  status_.cameras[static_cast<size_t>(worst)].state = DriftState::kDrifted;
  status_.cameras[static_cast<size_t>(worst)].drifted_at_ns = t_ns;
  // The others' windows held residuals the moved camera pulled: they start again without it.
  for (size_t c = 0; c < watches_.size(); ++c) {
    if (static_cast<int>(c) == worst) continue;
    watches_[c].window_count = watches_[c].window_next = 0;
  }
  finding.camera = worst;
  return finding;
}

}  // namespace irmocap
