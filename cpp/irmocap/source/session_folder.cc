#include "irmocap/source/session_folder.h"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "irmocap/util/atomic_file.h"
#include "irmocap/util/check.h"
#include "irmocap/util/regular_file.h"
#include "irmocap/util/internal/toml_helpers.h"

namespace irmocap {
namespace {

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) {
    while (!field.empty() && (field.back() == '\r' || field.back() == ' ')) field.pop_back();
    fields.push_back(field);
  }
  return fields;
}

// A TOML basic string: quotes, backslashes and control characters escaped.
std::string TomlQuote(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char escaped[8];
      std::snprintf(escaped, sizeof(escaped), "\\u%04x", static_cast<unsigned>(c));
      out += escaped;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

// A file a session.toml names: inside the session folder (one once read rig = "/etc/passwd").
std::string FileInFolder(const internal::TableReader& reader, const std::string& key, const std::string& name) {
  const std::filesystem::path path(name);
  const bool climbs = std::any_of(path.begin(), path.end(), [](const std::filesystem::path& part) { return part == ".."; });
  if (name.empty() || path.is_absolute() || climbs) {
    reader.Fail(key, "is '" + name + "'; name a file inside the session folder (no absolute path or '..')");
  }
  return name;
}

// The no_image rows of a recorder's dropped.csv (recorder.h); the other reasons concern frames
// that are not in the folder at all.
std::vector<std::pair<uint64_t, size_t>> ReadBlankImages(const std::filesystem::path& path,
                                                         const std::vector<std::string>& cameras,
                                                         uint64_t frame_count) {
  if (std::filesystem::exists(path)) RequireRegularFile(path, UINT64_MAX, "dropped.csv");
  std::ifstream in(path);
  if (!in) {
    IRMOCAP_THROW(FileError) << path.string() << ": session.toml [recording] names this file but it is missing "
                             << "(restore it, or remove 'dropped' from [recording] if the recording lost nothing)";
  }
  std::string line;
  std::getline(in, line);
  if (SplitCsvLine(line) != std::vector<std::string>{"recorded_frame", "source_frame", "camera", "reason"}) {
    IRMOCAP_THROW(FileError) << path.string() << ":1: header is '" << line
                             << "' but a recorder's dropped.csv starts 'recorded_frame,source_frame,camera,reason'";
  }
  std::vector<std::pair<uint64_t, size_t>> blank;
  size_t line_number = 1;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty() || line == "\r") continue;
    const auto fields = SplitCsvLine(line);
    if (fields.size() != 4) {
      IRMOCAP_THROW(FileError) << path.string() << ":" << line_number << ": expected 4 fields, found " << fields.size();
    }
    if (fields[3] != "no_image") continue;
    uint64_t frame = 0;
    const auto [ptr, ec] = std::from_chars(fields[0].data(), fields[0].data() + fields[0].size(), frame);
    if (ec != std::errc() || ptr != fields[0].data() + fields[0].size() || frame >= frame_count) {
      IRMOCAP_THROW(FileError) << path.string() << ":" << line_number << ": recorded_frame '" << fields[0]
                               << "' is not a frame of the session (it has " << frame_count << ")";
    }
    const auto camera = std::find(cameras.begin(), cameras.end(), fields[2]);
    if (camera == cameras.end()) {
      IRMOCAP_THROW(FileError) << path.string() << ":" << line_number << ": camera '" << fields[2]
                               << "' is not in session.toml's cameras";
    }
    blank.emplace_back(frame, static_cast<size_t>(camera - cameras.begin()));
  }
  std::sort(blank.begin(), blank.end());
  return blank;
}

}  // namespace

static SessionInfo SessionInfoLoadUnchecked(const std::filesystem::path& folder);

// Whatever goes wrong reading it (memory, a length, a stream) is a FileError naming the file.
SessionInfo SessionInfo::Load(const std::filesystem::path& folder) {
  return ReadingFile(folder, [&] { return SessionInfoLoadUnchecked(folder); });
}

static SessionInfo SessionInfoLoadUnchecked(const std::filesystem::path& folder) {
  if (!std::filesystem::is_directory(folder)) {
    IRMOCAP_THROW(FileError) << folder.string() << ": not a session folder (it does not exist or is not a folder)";
  }
  const std::filesystem::path toml_path = folder / "session.toml";
  const toml::table root = internal::ParseTomlFile(toml_path);
  internal::CheckFormat(root, toml_path, "irmocap.session", 1);
  const internal::TableReader reader(root, toml_path.string());
  reader.WarnUnknownKeys({"format", "cameras", "fps", "frame_count", "rig", "video", "truth", "simulator", "recording"});
  SessionInfo info;
  info.folder = folder;
  info.cameras = reader.RequireStrings("cameras");
  if (info.cameras.empty()) reader.Fail("cameras", "must list at least one camera");
  for (const std::string& camera : info.cameras) {
    // Each camera's images are <folder>/<camera>/: a name is one folder name, nothing that climbs out.
    const bool plain = !camera.empty() && camera != "." && camera != ".." &&
                       std::none_of(camera.begin(), camera.end(), [](char c) {
                         return c == '/' || c == '\\' || static_cast<unsigned char>(c) < 32;
                       });
    if (!plain) reader.Fail("cameras", "holds '" + camera + "'; a camera name is a plain folder name (no '/', '..')");
  }
  info.fps = reader.RequireNumber("fps");
  if (!(info.fps > 0.0) || info.fps > 1e6) reader.Fail("fps", "must be positive (at most 1e6 frames/s)");
  // At most one frame a frames.csv row (checked against the rows below); bounded before use.
  const int64_t count = reader.RequireIntegerIn("frame_count", 0, int64_t{1} << 40);
  info.frame_count = static_cast<uint64_t>(count);
  if (reader.Has("rig")) info.rig_file = FileInFolder(reader, "rig", reader.RequireString("rig"));
  if (reader.Has("truth")) info.truth_folder = FileInFolder(reader, "truth", reader.RequireString("truth"));
  if (const toml::table* video = root["video"].as_table()) {
    for (const auto& [key, value] : *video) {
      auto file = value.value_exact<std::string>();
      if (!file) reader.Fail("video." + std::string(key.str()), "must be a file name");
      info.video[std::string(key.str())] = FileInFolder(reader, "video." + std::string(key.str()), *file);
    }
  }
  if (const toml::table* recording = root["recording"].as_table()) {
    const internal::TableReader r(*recording, toml_path.string() + " [recording]");
    r.WarnUnknownKeys({"dropped_frames", "dropped", "stopped"});
    if (r.Has("dropped_frames")) {
      const int64_t dropped = r.RequireInteger("dropped_frames");
      if (dropped < 0) r.Fail("dropped_frames", "must not be negative");
      info.dropped_frames = static_cast<uint64_t>(dropped);
    }
    if (r.Has("dropped")) info.dropped_file = FileInFolder(r, "dropped", r.RequireString("dropped"));
    if (r.Has("stopped")) info.stopped = r.RequireString("stopped");
  }
  for (const auto& [camera, file] : info.video) {
    if (std::find(info.cameras.begin(), info.cameras.end(), camera) == info.cameras.end()) {
      IRMOCAP_THROW(FileError) << toml_path.string() << ": [video] names camera '" << camera
                               << "' which is not in 'cameras'";
    }
  }

  const std::filesystem::path csv_path = folder / "frames.csv";
  if (std::filesystem::exists(csv_path)) RequireRegularFile(csv_path, UINT64_MAX, "frames.csv");
  std::ifstream csv(csv_path);
  if (!csv) IRMOCAP_THROW(FileError) << csv_path.string() << ": file not found (every session needs frames.csv)";
  std::string line;
  std::getline(csv, line);
  const auto header = SplitCsvLine(line);
  std::vector<std::string> expected{"frame"};
  for (const auto& camera : info.cameras) expected.push_back(camera + "_t_ns");
  std::vector<std::string> with_checksums = expected;
  for (const auto& camera : info.cameras) with_checksums.push_back(camera + "_crc32");
  const bool checksums = header == with_checksums;  // folders before checksums have none
  if (checksums) expected = with_checksums;
  if (header != expected) {
    std::ostringstream want;
    for (size_t i = 0; i < expected.size(); ++i) want << (i ? "," : "") << expected[i];
    IRMOCAP_THROW(FileError) << csv_path.string() << ":1: header is '" << line << "' but session.toml's cameras need '"
                             << want.str() << "'";
  }
  // Reserved only as far as the file can hold rows (frame_count comes from a file too).
  const uint64_t csv_bytes = std::filesystem::file_size(csv_path);
  info.timestamps_ns.reserve(std::min<uint64_t>(info.frame_count, csv_bytes / (2 + 2 * info.cameras.size())));
  const size_t cameras = info.cameras.size();
  size_t line_number = 1;
  while (std::getline(csv, line)) {
    ++line_number;
    if (line.empty() || line == "\r") continue;
    const auto fields = SplitCsvLine(line);
    if (fields.size() != expected.size()) {
      IRMOCAP_THROW(FileError) << csv_path.string() << ":" << line_number << ": expected " << expected.size()
                               << " fields, found " << fields.size();
    }
    std::vector<int64_t> row;
    std::vector<uint32_t> crcs;
    for (size_t i = 0; i < fields.size(); ++i) {
      if (i > cameras) {  // a checksum: 8 hex digits
        uint32_t crc = 0;
        const auto [ptr, ec] = std::from_chars(fields[i].data(), fields[i].data() + fields[i].size(), crc, 16);
        if (ec != std::errc() || ptr != fields[i].data() + fields[i].size() || fields[i].size() != 8) {
          IRMOCAP_THROW(FileError) << csv_path.string() << ":" << line_number << ": field '" << expected[i]
                                   << "' is not a checksum (8 hex digits): '" << fields[i] << "'";
        }
        crcs.push_back(crc);
        continue;
      }
      int64_t value = 0;
      const auto [ptr, ec] = std::from_chars(fields[i].data(), fields[i].data() + fields[i].size(), value);
      if (ec != std::errc() || ptr != fields[i].data() + fields[i].size()) {
        IRMOCAP_THROW(FileError) << csv_path.string() << ":" << line_number << ": field '" << expected[i]
                                 << "' is not an integer: '" << fields[i] << "'";
      }
      if (i == 0) {
        if (value != static_cast<int64_t>(info.timestamps_ns.size())) {
          IRMOCAP_THROW(FileError) << csv_path.string() << ":" << line_number << ": frame number " << value
                                   << " where " << info.timestamps_ns.size() << " was expected (rows must be 0,1,2,...)";
        }
      } else {
        row.push_back(value);
      }
    }
    info.timestamps_ns.push_back(std::move(row));
    if (checksums) info.image_crc32.push_back(std::move(crcs));
    if (info.timestamps_ns.size() > info.frame_count) {
      // (stops at the first row too many: rows are only kept up to frame_count)
      IRMOCAP_THROW(FileError) << csv_path.string() << ": has " << info.timestamps_ns.size()
                               << " frame rows but session.toml says frame_count = " << info.frame_count;
    }
  }
  if (info.timestamps_ns.size() != info.frame_count) {
    IRMOCAP_THROW(FileError) << csv_path.string() << ": has " << info.timestamps_ns.size()
                             << " frame rows but session.toml says frame_count = " << info.frame_count;
  }
  if (!info.dropped_file.empty()) {
    info.blank_images = ReadBlankImages(folder / info.dropped_file, info.cameras, info.frame_count);
  }
  return info;
}

Rig SessionInfo::LoadRig() const {
  const std::filesystem::path rig_path = folder / rig_file;
  Rig rig = Rig::Load(rig_path);
  for (const auto& camera : cameras) {
    if (!rig.IndexOf(camera)) {
      std::ostringstream names;
      for (const auto& n : rig.Names()) names << " '" << n << "'";
      IRMOCAP_THROW(FileError) << (folder / "session.toml").string() << ": camera '" << camera
                               << "' is not in the rig " << rig_path.string() << " (its cameras:" << names.str() << ")";
    }
  }
  return rig;
}

std::filesystem::path SessionInfo::ImagePath(size_t camera, uint64_t frame) const {
  char name[32];
  std::snprintf(name, sizeof(name), "%06llu.png", static_cast<unsigned long long>(frame));
  return folder / cameras.at(camera) / name;
}

std::string SessionInfo::SessionToml() const {
  std::ostringstream out;
  out << std::setprecision(17) << "format = \"irmocap.session/1\"\ncameras = [";
  for (size_t i = 0; i < cameras.size(); ++i) out << (i ? ", " : "") << '"' << cameras[i] << '"';
  out << "]\nfps = " << fps << "\nframe_count = " << frame_count << "\nrig = \"" << rig_file << "\"\n";
  if (!truth_folder.empty()) out << "truth = \"" << truth_folder << "\"\n";
  if (!video.empty()) {
    out << "\n[video]\n";
    for (const auto& [camera, file] : video) out << camera << " = \"" << file << "\"\n";
  }
  if (dropped_frames > 0 || !dropped_file.empty() || !stopped.empty()) {
    out << "\n[recording]\ndropped_frames = " << dropped_frames << "\n";
    if (!dropped_file.empty()) out << "dropped = \"" << dropped_file << "\"\n";
    if (!stopped.empty()) out << "stopped = " << TomlQuote(stopped) << "\n";
  }
  return out.str();
}

std::string SessionInfo::FramesCsv() const {
  std::ostringstream out;
  out << "frame";
  for (const auto& camera : cameras) out << ',' << camera << "_t_ns";
  const bool checksums = !image_crc32.empty();
  if (checksums) {
    for (const auto& camera : cameras) out << ',' << camera << "_crc32";
  }
  out << '\n';
  char hex[16];
  for (size_t f = 0; f < timestamps_ns.size(); ++f) {
    out << f;
    for (int64_t t : timestamps_ns[f]) out << ',' << t;
    if (checksums) {
      for (uint32_t crc : image_crc32[f]) {
        std::snprintf(hex, sizeof(hex), "%08x", crc);
        out << ',' << hex;
      }
    }
    out << '\n';
  }
  return out.str();
}

}  // namespace irmocap
