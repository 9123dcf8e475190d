#pragma once
// The thesis' RAW skeleton export (SYSTEM.md §7, thesis §5.5.4 and appendix E.7): a header comment
// that explains the format, then the number of skeleton records, then one "x y z" line per joint
// (mm, world frame, space separated) in the fixed H-Anim order the header lists. A joint not found
// is written "nan nan nan".
#include <filesystem>
#include <span>
#include <vector>

#include "irmocap/io/marker_trajectories.h"
#include "irmocap/skeleton/skeleton.h"

namespace irmocap {

struct RawWriteOptions {
  bool overwrite = false;
  double rate_hz = 0.0;  // noted in the header when > 0
};

// Atomic (temporary file + rename). Throws FileError (exists, disk full, permission).
void WriteRaw(const std::filesystem::path& path, std::span<const Skeleton> records, const RawWriteOptions& options = {});
// Throws FileError naming the line.
std::vector<Skeleton> ReadRaw(const std::filesystem::path& path);
// How many records fit into `memory_budget_bytes` when collected in memory before writing (the
// thesis' capture limit).
size_t RawRecordCapacity(size_t memory_budget_bytes);

}  // namespace irmocap
