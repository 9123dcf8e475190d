#include "irmocap/io/raw.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "irmocap/io/marker_trajectories.h"
#include "irmocap/util/atomic_file.h"
#include "irmocap/util/check.h"
#include "irmocap/util/regular_file.h"

namespace irmocap {

void WriteRaw(const std::filesystem::path& path, std::span<const Skeleton> records, const RawWriteOptions& options) {
  RefuseOverwrite(path, options.overwrite);
  std::ostringstream out;
  out << "# irmocap RAW skeleton export (the thesis' RAW format).\n"
      << "# Lines starting with '#' are comments. The first other line is the number of skeleton\n"
      << "# records R; then R records of " << kNumJoints << " lines, one joint per line: \"x y z\" in mm\n"
      << "# in the world frame (Z up), space separated; \"nan nan nan\" where the joint was not found.\n";
  if (options.rate_hz > 0.0) out << "# frame rate: " << options.rate_hz << " Hz\n";
  out << "# joint order in every record (H-Anim names):\n";
  for (size_t j = 0; j < kNumJoints; ++j) out << "#   " << j + 1 << " " << JointName(static_cast<Joint>(j)) << "\n";
  out << records.size() << "\n" << std::fixed << std::setprecision(3);
  for (const Skeleton& skeleton : records) {
    for (size_t j = 0; j < kNumJoints; ++j) {
      const auto p = skeleton.Get(static_cast<Joint>(j));
      if (p) {
        out << p->x + 0.0 << " " << p->y + 0.0 << " " << p->z + 0.0 << "\n";  // + 0.0: no "-0.000"
      } else {
        out << "nan nan nan\n";
      }
    }
  }
  WriteFileAtomically(path, out.str());
}

static std::vector<Skeleton> ReadRawUnchecked(const std::filesystem::path& path);

// Whatever goes wrong reading it (memory, a length, a stream) is a FileError naming the file.
std::vector<Skeleton> ReadRaw(const std::filesystem::path& path) {
  return ReadingFile(path, [&] { return ReadRawUnchecked(path); });
}

static std::vector<Skeleton> ReadRawUnchecked(const std::filesystem::path& path) {
  const std::string file = path.string();
  const uint64_t file_bytes = RequireRegularFile(path, UINT64_MAX, "RAW file");
  std::ifstream in(path);
  if (!in) IRMOCAP_THROW(FileError) << file << ": cannot open (missing or unreadable)";
  std::vector<Skeleton> records;
  size_t expected = 0, line_number = 0, joint = 0;
  bool have_count = false;
  for (std::string line; std::getline(in, line);) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    if (!have_count) {
      if (!(fields >> expected)) IRMOCAP_THROW(FileError) << file << ":" << line_number << ": expected the record count";
      // A record is 20 lines of at least "x y z\n": a count the file cannot hold is refused
      // before it sizes anything.
      if (expected > file_bytes / (kNumJoints * 6)) {
        IRMOCAP_THROW(FileError) << file << ":" << line_number << ": " << expected << " records cannot fit in "
                                 << file_bytes << " bytes (the count is wrong, or the file was cut short)";
      }
      have_count = true;
      records.reserve(expected);
      continue;
    }
    std::string text[3];
    if (!(fields >> text[0] >> text[1] >> text[2])) {
      IRMOCAP_THROW(FileError) << file << ":" << line_number << ": expected \"x y z\"";
    }
    double v[3];
    bool missing = false;
    for (int k = 0; k < 3; ++k) {
      if (text[k] == "nan") {
        missing = true;
        continue;
      }
      const auto [end, error] = std::from_chars(text[k].data(), text[k].data() + text[k].size(), v[k]);
      if (error != std::errc() || end != text[k].data() + text[k].size() || !std::isfinite(v[k])) {
        IRMOCAP_THROW(FileError) << file << ":" << line_number << ": '" << text[k] << "' is not a number";
      }
    }
    if (joint == 0) records.emplace_back();
    if (!missing) records.back().Set(static_cast<Joint>(joint), Vec3d(v[0], v[1], v[2]));
    joint = (joint + 1) % kNumJoints;
  }
  if (!have_count) IRMOCAP_THROW(FileError) << file << ": no record count (empty file?)";
  if (records.size() != expected || joint != 0) {
    IRMOCAP_THROW(FileError) << file << ": says " << expected << " records but holds " << records.size()
                             << (joint ? " (the last incomplete)" : "") << "; truncated?";
  }
  return records;
}

size_t RawRecordCapacity(size_t memory_budget_bytes) { return memory_budget_bytes / sizeof(Skeleton); }

}  // namespace irmocap
