#pragma once
// Labelled 3D trajectories, what the text exporters (TRC, CSM) write: per frame one position per
// label, millimetres, NaN where the marker (or joint) is missing.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "irmocap/geometry/types.h"

namespace irmocap {

struct MarkerTrajectories {
  double rate_hz = 0.0;
  uint32_t first_frame = 1;
  std::vector<std::string> labels;
  size_t num_frames = 0;
  std::vector<Vec3d> positions_mm;  // [frame * labels.size() + marker], NaN where missing
  // Throws std::invalid_argument; `forbidden` are characters a label may not contain in the format.
  void Check(const char* format, const char* forbidden) const;
};

// Exporters refuse to replace a file unless asked: FileError naming it.
void RefuseOverwrite(const std::filesystem::path& path, bool overwrite);

}  // namespace irmocap
