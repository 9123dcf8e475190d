#include "irmocap/io/csm.h"

#include <cctype>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

#include "irmocap/util/atomic_file.h"
#include "irmocap/util/check.h"

namespace irmocap {
namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

void WriteCsm(const std::filesystem::path& path, const MarkerTrajectories& data, bool overwrite) {
  data.Check("CSM", " \t\n\r$");
  RefuseOverwrite(path, overwrite);
  std::ostringstream out;
  out << std::fixed << std::setprecision(5);
  out << "$Filename " << path.filename().string() << "\n";
  out << "$Date 1/1/2000\n$Time 00:00:00\n$Actor 1\n$Comments written by irmocap, millimetres\n";
  out << "$FirstFrame " << data.first_frame << "\n$LastFrame " << data.first_frame + data.num_frames - 1 << "\n";
  out << "$Spline\n$Rate " << std::setprecision(3) << data.rate_hz << std::setprecision(5) << "\n\n$Order\n";
  for (size_t m = 0; m < data.labels.size(); ++m) out << (m ? " " : "") << data.labels[m];
  out << "\n\n$Points\n";
  const size_t n = data.labels.size();
  for (size_t f = 0; f < data.num_frames; ++f) {
    out << data.first_frame + f;
    for (size_t m = 0; m < n; ++m) {
      const Vec3d& p = data.positions_mm[f * n + m];
      if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) {
        out << " " << p.x << " " << p.y << " " << p.z;
      } else {
        out << " DROPOUT";
      }
    }
    out << "\n";
  }
  WriteFileAtomically(path, out.str());
}

MarkerTrajectories ReadCsm(const std::filesystem::path& path) {
  const std::string file = path.string();
  std::ifstream in(path);
  if (!in) IRMOCAP_THROW(FileError) << file << ": cannot open (missing or unreadable)";
  MarkerTrajectories data;
  enum class Section { kHeader, kOrder, kPoints } section = Section::kHeader;
  size_t line_number = 0;
  bool have_order = false;
  for (std::string line; std::getline(in, line);) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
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
        for (std::string label; words >> label;) data.labels.push_back(label);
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
      data.labels.push_back(first);
      for (std::string label; words >> label;) data.labels.push_back(label);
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
