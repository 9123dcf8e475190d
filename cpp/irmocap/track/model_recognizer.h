#pragma once
// Finds rigid models among a frame's unlabeled 3D points (SYSTEM.md §2.5): any number of models,
// each from >= 3 matching markers out of N, robust to ghosts and extra markers.
//
// For a model, every pair of its markers is compared with every pair of points whose distance
// matches within the tolerance; a third point matching both distances to a third marker gives
// a hypothesis, posed by a rigid fit. The pose predicts the other markers, which take the
// nearest unused point within the tolerance; the pose is refit over all matched markers. The
// hypothesis with the most matched markers (then the lowest residual) wins; the search stops
// at the first hypothesis that matches every marker. Models are searched largest first and a
// point serves one model only.
#include <span>
#include <vector>

#include "irmocap/track/rigid_model.h"

namespace irmocap {

class ModelRecognizer {
 public:
  explicit ModelRecognizer(std::vector<RigidModel> models);  // checks every model

  // matches->at(m) for models()[m]; `points` in world mm (ghosts and free markers included).
  void Recognize(std::span<const Vec3d> points, std::vector<ModelMatch>* matches);

  const std::vector<RigidModel>& models() const { return models_; }

 private:
  struct Hypothesis {
    Rigid3 world_from_model;
    double rms_mm = 0.0;
    int matched = 0;
  };
  bool Evaluate(const RigidModel& model, std::span<const Vec3d> points, Hypothesis* hypothesis);

  std::vector<RigidModel> models_;
  std::vector<std::vector<double>> model_distances_;  // per model, i * n + j
  std::vector<size_t> search_order_;                  // largest model first
  // Scratch, reused.
  std::vector<bool> used_;
  std::vector<int32_t> assignment_, best_assignment_;
  std::vector<Vec3d> fit_source_, fit_target_;
  std::vector<double> point_distances_;  // np x np
};

}  // namespace irmocap
