#include "irmocap/io/csm.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

#include "irmocap/util/atomic_file.h"
#include "irmocap/util/check.h"
#include "irmocap/util/regular_file.h"
#include "irmocap/util/text.h"

namespace irmocap {
namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

std::string CsmHeader(const std::string& file_name, const MarkerTrajectories& data, size_t num_frames) {
  std::ostringstream out;
  out << "$Filename " << file_name << "\n";
  out << "$Date 1/1/2000\n$Time 00:00:00\n$Actor 1\n$Comments written by irmocap, millimetres\n";
  out << "$FirstFrame " << data.first_frame << "\n$LastFrame " << data.first_frame + num_frames - 1 << "\n";
  out << "$Spline\n$Rate " << std::fixed << std::setprecision(3) << data.rate_hz << "\n\n$Order\n";
  for (size_t m = 0; m < data.labels.size(); ++m) out << (m ? " " : "") << data.labels[m];
  out << "\n\n$Points\n";
  return out.str();
}

void AppendCsmRow(std::string& out, uint64_t frame_number, std::span<const Vec3d> positions) {
  char buffer[96];
  int n = std::snprintf(buffer, sizeof(buffer), "%llu", static_cast<unsigned long long>(frame_number));
  out.append(buffer, static_cast<size_t>(n));
  for (const Vec3d& p : positions) {
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) {
      n = std::snprintf(buffer, sizeof(buffer), " %.5f %.5f %.5f", p.x, p.y, p.z);
      out.append(buffer, static_cast<size_t>(n));
    } else {
      out += " DROPOUT";
    }
  }
  out += "\n";
}

void WriteCsm(const std::filesystem::path& path, const MarkerTrajectories& data, bool overwrite) {
  data.Check("CSM", " \t\n\r$");
  RefuseOverwrite(path, overwrite);
  const size_t n = data.labels.size();
  std::string out = CsmHeader(path.filename().string(), data, data.num_frames);
  for (size_t f = 0; f < data.num_frames; ++f)
    AppendCsmRow(out, data.first_frame + f, std::span<const Vec3d>(data.positions_mm.data() + f * n, n));
  WriteFileAtomically(path, out);
}

static MarkerTrajectories ReadCsmUnchecked(const std::filesystem::path& path);

// Whatever goes wrong reading it (memory, a length, a stream) is a FileError naming the file.
MarkerTrajectories ReadCsm(const std::filesystem::path& path) {
  return ReadingFile(path, [&] { return ReadCsmUnchecked(path); });
}

static MarkerTrajectories ReadCsmUnchecked(const std::filesystem::path& path) {
  const std::string file = path.string();
  RequireRegularFile(path, UINT64_MAX, "CSM file");
  std::ifstream in(path);
  if (!in) IRMOCAP_THROW(FileError) << file << ": cannot open (missing or unreadable)";
  MarkerTrajectories data;
  enum class Section { kHeader, kOrder, kPoints } section = Section::kHeader;
  size_t line_number = 0;
  bool have_order = false;
  for (std::string line; std::getline(in, line);) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;  // blank: no stream for it
    std::istringstream words(line);
    std::string first;
    if (!(words >> first)) continue;
    if (first[0] == '$') {
      const std::string key = Lower(first);
      if (key == "$rate") {
        if (!(words >> data.rate_hz)) IRMOCAP_THROW(FileError) << file << ":" << line_number << ": $Rate needs a number";
      } else if (key == "$firstframe") {
        words >> data.first_frame;
      } else if (key == "$order") {
        section = Section::kOrder;
        for (std::string label; words >> label;) data.labels.push_back(Utf8FromUtf8OrLatin1(label));
        have_order = !data.labels.empty();
      } else if (key == "$points") {
        if (!have_order) IRMOCAP_THROW(FileError) << file << ":" << line_number << ": $Points before any $Order labels";
        section = Section::kPoints;
      } else {
        section = Section::kHeader;
      }
      continue;
    }
    if (section == Section::kOrder) {
      data.labels.push_back(Utf8FromUtf8OrLatin1(first));
      for (std::string label; words >> label;) data.labels.push_back(Utf8FromUtf8OrLatin1(label));
      have_order = true;
      continue;
    }
    if (section != Section::kPoints) continue;
    // A frame line: the frame number, then x y z or DROPOUT per label.
    for (size_t m = 0; m < data.labels.size(); ++m) {
      std::string token;
      if (!(words >> token)) {
        IRMOCAP_THROW(FileError) << file << ":" << line_number << ": frame " << first << " has " << m << " of "
                                 << data.labels.size() << " markers";
      }
      if (Lower(token) == "dropout") {
        data.positions_mm.push_back(Vec3d(std::numeric_limits<double>::quiet_NaN()));
        continue;
      }
      Vec3d p;
      try {
        p.x = std::stod(token);
        std::string y, z;
        if (!(words >> y >> z)) throw std::invalid_argument("short");
        p.y = std::stod(y);
        p.z = std::stod(z);
      } catch (const std::exception&) {
        IRMOCAP_THROW(FileError) << file << ":" << line_number << ": marker " << data.labels[m]
                                 << " is not 'x y z' or DROPOUT";
      }
      data.positions_mm.push_back(p);
    }
    ++data.num_frames;
  }
  if (!have_order) IRMOCAP_THROW(FileError) << file << ": no $Order section: not a CSM file";
  if (!(data.rate_hz > 0.0)) IRMOCAP_THROW(FileError) << file << ": no $Rate (frames per second)";
  return data;
}

}  // namespace irmocap
