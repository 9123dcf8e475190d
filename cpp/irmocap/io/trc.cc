#include "irmocap/io/trc.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <limits>
#include <optional>
#include <sstream>

#include "irmocap/util/atomic_file.h"
#include "irmocap/util/check.h"
#include "irmocap/util/regular_file.h"
#include "irmocap/util/text.h"

namespace irmocap {
namespace {

// The fields of a line, as views into it; at most `max_fields` (the last holds the rest), so
// that a line of a million tabs costs no million strings.
std::vector<std::string_view> SplitTabs(std::string_view line, size_t max_fields = SIZE_MAX) {
  std::vector<std::string_view> out;
  size_t begin = 0;
  while (out.size() + 1 < max_fields) {
    const size_t tab = line.find('\t', begin);
    if (tab == std::string_view::npos) break;
    out.push_back(line.substr(begin, tab - begin));
    begin = tab + 1;
  }
  out.push_back(line.substr(begin));
  return out;
}

std::string Trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return "";
  return std::string(s.substr(b, s.find_last_not_of(" \t\r") - b + 1));
}

// Limits that keep the reader's memory in proportion to the file (a few times its size).
constexpr size_t kMaxHeaderLineBytes = size_t{4} << 20;
constexpr size_t kMaxMarkers = 100000;

std::optional<double> ParseNumber(std::string_view field) {
  const std::string t = Trim(field);
  if (t.empty()) return std::nullopt;
  double v = 0.0;
  const auto [end, error] = std::from_chars(t.data(), t.data() + t.size(), v);
  if (error != std::errc() || end != t.data() + t.size()) return std::nullopt;
  return v;
}

}  // namespace

static TrcData ReadTrcUnchecked(const std::filesystem::path& path);

// Whatever goes wrong reading it (memory, a length, a stream) is a FileError naming the file.
TrcData ReadTrc(const std::filesystem::path& path) {
  return ReadingFile(path, [&] { return ReadTrcUnchecked(path); });
}

static TrcData ReadTrcUnchecked(const std::filesystem::path& path) {
  const std::string file = path.string();
  RequireRegularFile(path, UINT64_MAX, "TRC file");
  std::ifstream in(path);
  if (!in) IRMOCAP_THROW(FileError) << file << ": cannot open (missing or unreadable)";
  // The five header lines are kept; the data rows are parsed as they are read (memory in
  // proportion to the file: a file of empty lines once cost 32 bytes a byte).
  std::vector<std::string> lines;
  auto fail = [&](size_t line, const std::string& what) {
    IRMOCAP_THROW(FileError) << file << ":" << line + 1 << ": " << what;
  };
  for (std::string line; lines.size() < 5 && std::getline(in, line);) {
    if (line.size() > kMaxHeaderLineBytes) fail(lines.size(), "a header line longer than 4 MB: not a TRC file");
    lines.push_back(line);
  }
  if (lines.size() < 5 || !lines[0].starts_with("PathFileType")) fail(0, "not a TRC file (no PathFileType line)");
  const std::vector<std::string_view> keys = SplitTabs(lines[1]), values = SplitTabs(lines[2]);
  TrcData data;
  size_t num_markers = 0, num_frames = 0;
  // A count from the header, checked before it is converted (a float beyond range is undefined).
  auto WholeNumber = [&](double v, const std::string& key) -> size_t {
    if (!(v >= 0.0 && v <= 4294967295.0) || v != std::floor(v)) {
      fail(2, key + " is " + std::to_string(v) + "; a whole number from 0 to 4294967295 expected");
    }
    return static_cast<size_t>(v);
  };
  for (size_t k = 0; k < keys.size() && k < values.size(); ++k) {
    const std::string key = Trim(keys[k]);
    const auto v = ParseNumber(values[k]);
    if (key == "DataRate" && v) data.rate_hz = *v;
    else if (key == "CameraRate" && v) data.camera_rate_hz = *v;
    else if (key == "NumFrames" && v) num_frames = WholeNumber(*v, "NumFrames");
    else if (key == "NumMarkers" && v) num_markers = WholeNumber(*v, "NumMarkers");
    else if (key == "Units") data.units = Trim(values[k]);
    else if (key == "OrigDataStartFrame" && v) data.first_frame = static_cast<uint32_t>(WholeNumber(*v, key));
  }
  if (!(data.rate_hz > 0.0)) fail(2, "DataRate is missing or not positive");
  double to_mm = 1.0;
  if (data.units == "m") to_mm = 1000.0;
  else if (data.units == "cm") to_mm = 10.0;
  else if (data.units != "mm") fail(2, "Units is '" + data.units + "'; mm, cm or m expected");
  // Marker names: every third field from the third on.
  const std::vector<std::string_view> header = SplitTabs(lines[3]);
  for (size_t k = 2; k < header.size(); k += 3) {
    const std::string name = Trim(header[k]);
    if (!name.empty()) data.labels.push_back(Utf8FromUtf8OrLatin1(name));  // lab files write Latin-1
  }
  if (data.labels.size() > kMaxMarkers) fail(3, "names more than 100000 markers");
  if (num_markers != 0 && data.labels.size() != num_markers) {
    fail(3, "names " + std::to_string(data.labels.size()) + " markers but NumMarkers is " + std::to_string(num_markers));
  }
  const size_t n = data.labels.size();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // Two passes: count the data rows, then reserve exactly what they hold (a growing vector
  // would briefly need three times as much).
  const std::streampos data_begin = in.tellg();
  size_t rows = 0;
  for (std::string text; std::getline(in, text);) rows += !Trim(text).empty();
  in.clear();
  in.seekg(data_begin);
  data.positions_mm.reserve(rows * n);
  std::string text;
  for (size_t line = 5; std::getline(in, text); ++line) {
    if (Trim(text).empty()) continue;
    const std::vector<std::string_view> fields = SplitTabs(text, 2 + 3 * n + 1);
    if (!ParseNumber(fields[0])) fail(line, "a data row must start with its frame number");
    // Every row has its frame, time and three fields a marker (empty for a missing one): so the
    // positions kept stay in proportion to the file, whatever the header claims.
    if (fields.size() < 2 + 3 * n) {
      fail(line, "has " + std::to_string(fields.size()) + " fields; with " + std::to_string(n) +
                     " markers a row has " + std::to_string(2 + 3 * n) +
                     " (frame, time, then x y z a marker, empty where it is missing)");
    }
    for (size_t m = 0; m < n; ++m) {
      Vec3d p(nan);
      bool missing = false;
      for (size_t c = 0; c < 3; ++c) {
        const size_t k = 2 + 3 * m + c;
        const auto v = k < fields.size() ? ParseNumber(fields[k]) : std::nullopt;
        if (!v) {
          if (k < fields.size() && !Trim(fields[k]).empty()) fail(line, "field " + std::to_string(k + 1) + " is not a number");
          missing = true;
          continue;
        }
        p[static_cast<int>(c)] = *v * to_mm;
      }
      // A sample at exactly the origin is a gap, as in C3D: exporters of OpenSim-era labs (the
      // Delaware running data of opensim-models) write 0 0 0 where a marker was not seen; fed as a
      // point it would sit among the feet of a subject standing near the origin.
      missing |= p.x == 0.0 && p.y == 0.0 && p.z == 0.0;
      data.positions_mm.push_back(missing ? Vec3d(nan) : p);
    }
    ++data.num_frames;
  }
  if (num_frames != 0 && data.num_frames != num_frames) {
    fail(2, "NumFrames is " + std::to_string(num_frames) + " but the file has " + std::to_string(data.num_frames) +
                " data rows (truncated?)");
  }
  return data;
}

std::string TrcHeader(const std::string& file_name, const MarkerTrajectories& data, size_t num_frames,
                      double camera_rate_hz) {
  const size_t n = data.labels.size();
  const double camera_rate = camera_rate_hz > 0.0 ? camera_rate_hz : data.rate_hz;
  std::ostringstream out;
  out << std::fixed << std::setprecision(2);
  out << "PathFileType\t4\t(X/Y/Z)\t" << file_name << "\n";
  out << "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n";
  out << data.rate_hz << "\t" << camera_rate << "\t" << num_frames << "\t" << n << "\tmm\t" << data.rate_hz << "\t"
      << data.first_frame << "\t" << num_frames << "\n";
  out << "Frame#\tTime";
  for (const std::string& l : data.labels) out << "\t" << l << "\t\t";
  out << "\n\t";
  for (size_t m = 1; m <= n; ++m) out << "\tX" << m << "\tY" << m << "\tZ" << m;
  out << "\n\n";
  return out.str();
}

void AppendTrcRow(std::string& out, uint32_t first_frame, double rate_hz, size_t frame, std::span<const Vec3d> positions) {
  char buffer[64];
  int n = std::snprintf(buffer, sizeof(buffer), "%zu\t%.5f", first_frame + frame, static_cast<double>(frame) / rate_hz);
  out.append(buffer, static_cast<size_t>(n));
  for (const Vec3d& p : positions) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      out += "\t\t\t";
      continue;
    }
    n = std::snprintf(buffer, sizeof(buffer), "\t%.5f\t%.5f\t%.5f", p.x, p.y, p.z);
    out.append(buffer, static_cast<size_t>(n));
  }
  out += "\n";
}

void WriteTrc(const std::filesystem::path& path, const TrcData& data, bool overwrite) {
  data.Check();
  RefuseOverwrite(path, overwrite);
  const size_t n = data.labels.size();
  std::string out = TrcHeader(path.filename().string(), data, data.num_frames, data.camera_rate_hz);
  for (size_t f = 0; f < data.num_frames; ++f)
    AppendTrcRow(out, data.first_frame, data.rate_hz, f, std::span<const Vec3d>(data.positions_mm.data() + f * n, n));
  WriteFileAtomically(path, out);
}

}  // namespace irmocap
