#include "irmocap/io/marker_trajectories.h"

#include <cmath>

#include "irmocap/util/check.h"

namespace irmocap {

void MarkerTrajectories::Check(const char* format, const char* forbidden) const {
  IRMOCAP_THROW_CHECK(rate_hz > 0.0 && std::isfinite(rate_hz)) << format << ": rate_hz must be positive";
  IRMOCAP_THROW_CHECK(positions_mm.size() == num_frames * labels.size())
      << format << ": " << positions_mm.size() << " positions for " << num_frames << " frames of " << labels.size()
      << " markers";
  for (const std::string& l : labels) {
    IRMOCAP_THROW_CHECK(!l.empty() && l.find_first_of(forbidden) == std::string::npos)
        << format << ": marker labels must be non-empty and free of whitespace the format cannot hold ('" << l << "')";
  }
}

void RefuseOverwrite(const std::filesystem::path& path, bool overwrite) {
  if (!overwrite && std::filesystem::exists(path)) {
    IRMOCAP_THROW(FileError) << path.string() << ": exists; choose another name or allow overwriting";
  }
}

}  // namespace irmocap
