#include "irmocap/io/c3d.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <optional>

#include "irmocap/io/marker_trajectories.h"
#include "irmocap/io/point_kinds.h"
#include "irmocap/util/atomic_file.h"
#include "irmocap/util/check.h"
#include "irmocap/util/regular_file.h"
#include "irmocap/util/text.h"

namespace irmocap {
namespace {

constexpr int kBlock = 512;
// The largest C3D this reader takes (it holds the file in memory, then the points as doubles).
constexpr uint64_t kMaxC3dBytes = 2ull << 30;
constexpr uint8_t kIntel = 84, kDec = 85, kMips = 86;

// Reads numbers from the file's bytes in its processor's byte order and float format.
class Bytes {
 public:
  Bytes(const std::vector<uint8_t>& data, uint8_t processor, const std::string& file)
      : data_(data), processor_(processor), file_(file) {}

  void Need(size_t pos, size_t count, const char* what) const {
    if (pos + count > data_.size()) {
      IRMOCAP_THROW(FileError) << file_ << ": truncated C3D file: " << what << " at byte " << pos << " lies beyond its "
                               << data_.size() << " bytes";
    }
  }
  uint8_t U8(size_t pos) const {
    Need(pos, 1, "a byte");
    return data_[pos];
  }
  int8_t I8(size_t pos) const { return static_cast<int8_t>(U8(pos)); }
  uint16_t U16(size_t pos) const {
    Need(pos, 2, "a 16-bit word");
    return processor_ == kMips ? static_cast<uint16_t>(data_[pos] << 8 | data_[pos + 1])
                               : static_cast<uint16_t>(data_[pos + 1] << 8 | data_[pos]);
  }
  int16_t I16(size_t pos) const { return static_cast<int16_t>(U16(pos)); }
  float F32(size_t pos) const {
    Need(pos, 4, "a float");
    const uint8_t* b = data_.data() + pos;
    if (processor_ == kDec) return DecToIeee(b);
    uint32_t bits;
    if (processor_ == kMips) {
      bits = static_cast<uint32_t>(b[0]) << 24 | static_cast<uint32_t>(b[1]) << 16 | static_cast<uint32_t>(b[2]) << 8 | b[3];
    } else {
      bits = static_cast<uint32_t>(b[3]) << 24 | static_cast<uint32_t>(b[2]) << 16 | static_cast<uint32_t>(b[1]) << 8 | b[0];
    }
    return std::bit_cast<float>(bits);
  }

 private:
  const std::vector<uint8_t>& data_;
  uint8_t processor_;
  const std::string& file_;
};

struct Parameter {
  int type = 0;  // -1 char, 1 byte, 2 int16, 4 float
  std::vector<int> dims;
  size_t data_pos = 0;
};

std::string Upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

std::string TrimRight(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  return s;
}

// "GROUP:NAME" -> parameter.
using Parameters = std::map<std::string, Parameter>;

Parameters ParseParameters(const Bytes& bytes, size_t start, size_t end, const std::string& file) {
  std::map<int, std::string> groups;
  struct Pending {
    int group;
    std::string name;
    Parameter parameter;
  };
  std::vector<Pending> pending;
  size_t pos = start;
  while (pos + 2 <= end) {
    const int nchars = std::abs(static_cast<int>(bytes.I8(pos)));
    if (nchars == 0) break;
    const int id = bytes.I8(pos + 1);
    bytes.Need(pos + 2, static_cast<size_t>(nchars) + 2, "a parameter name");
    std::string name;
    for (int k = 0; k < nchars; ++k) name.push_back(static_cast<char>(bytes.U8(pos + 2 + static_cast<size_t>(k))));
    const size_t offset_pos = pos + 2 + static_cast<size_t>(nchars);
    const int offset = bytes.I16(offset_pos);
    if (id < 0) {
      groups[-id] = Upper(TrimRight(name));
    } else if (id > 0) {
      Parameter p;
      p.type = bytes.I8(offset_pos + 2);
      const int ndims = bytes.U8(offset_pos + 3);
      for (int d = 0; d < ndims; ++d) p.dims.push_back(bytes.U8(offset_pos + 4 + static_cast<size_t>(d)));
      p.data_pos = offset_pos + 4 + static_cast<size_t>(ndims);
      pending.push_back({id, Upper(TrimRight(name)), p});
    }
    if (offset == 0) break;  // the last entry
    if (offset < 0) {
      IRMOCAP_THROW(FileError) << file << ": broken C3D parameter section (a negative offset at byte " << offset_pos << ")";
    }
    pos = offset_pos + static_cast<size_t>(offset);
  }
  Parameters out;
  for (Pending& p : pending) {
    const auto group = groups.find(p.group);
    if (group != groups.end()) out[group->second + ":" + p.name] = p.parameter;
  }
  return out;
}

size_t Count(const Parameter& p) {
  size_t n = 1;
  for (int d : p.dims) n *= static_cast<size_t>(d);
  return n;
}

std::optional<double> Number(const Bytes& bytes, const Parameters& params, const std::string& key) {
  const auto it = params.find(key);
  if (it == params.end()) return std::nullopt;
  const Parameter& p = it->second;
  switch (p.type) {
    case 1: return bytes.U8(p.data_pos);
    case 2: return bytes.I16(p.data_pos);
    case 4: return bytes.F32(p.data_pos);
    default: return std::nullopt;
  }
}

// A parameter that must be a whole number in [min, max], checked before it is used as a size or
// an index (a POINT:USED retyped to the float 5e8 once made the reader allocate 16 GB; a float
// beyond int's range converted to int is undefined). C3D's 16-bit counts are unsigned in
// practice: a negative int16 reads as its unsigned value where `unsigned16` is set.
std::optional<int64_t> WholeNumber(const Bytes& bytes, const Parameters& params, const std::string& key, int64_t min,
                                   int64_t max, const std::string& file, bool unsigned16 = true) {
  std::optional<double> value = Number(bytes, params, key);
  if (!value) return std::nullopt;
  if (unsigned16 && params.at(key).type == 2 && *value < 0) *value += 65536.0;
  if (!std::isfinite(*value) || *value != std::floor(*value) || *value < static_cast<double>(min) ||
      *value > static_cast<double>(max)) {
    IRMOCAP_THROW(FileError) << file << ": " << key << " is " << *value << "; a whole number from " << min << " to "
                             << max << " expected";
  }
  return static_cast<int64_t>(*value);
}

std::vector<std::string> Strings(const Bytes& bytes, const Parameters& params, const std::string& key) {
  std::vector<std::string> out;
  const auto it = params.find(key);
  if (it == params.end() || it->second.type != -1) return out;
  const Parameter& p = it->second;
  if (p.dims.empty()) return out;
  const size_t length = static_cast<size_t>(p.dims[0]);
  const size_t count = p.dims.size() > 1 ? Count(p) / std::max<size_t>(length, 1) : 1;
  bytes.Need(p.data_pos, length * count, "a text parameter");
  for (size_t i = 0; i < count; ++i) {
    std::string s;
    for (size_t k = 0; k < length; ++k) s.push_back(static_cast<char>(bytes.U8(p.data_pos + i * length + k)));
    out.push_back(Utf8FromUtf8OrLatin1(TrimRight(s)));  // lab files write Latin-1
  }
  return out;
}

std::string WithoutSubject(const std::string& label) {
  const size_t colon = label.rfind(':');
  return colon == std::string::npos ? label : label.substr(colon + 1);
}

// Each label's kind: the file's own lists of model outputs first, then Plug-in-Gait's names.
std::vector<std::string> ReadPointKinds(const Bytes& bytes, const Parameters& params,
                                        const std::vector<std::string>& labels) {
  std::map<std::string, std::string> listed;  // label without its subject prefix -> kind
  auto add = [&](const std::string& parameter, std::string_view kind) {
    for (const std::string& label : Strings(bytes, params, "POINT:" + parameter))
      if (!label.empty()) listed.emplace(WithoutSubject(label), kind);
  };
  for (std::string_view kind : PointKinds())
    if (const auto list = C3dListOf(kind)) add(std::string(list->parameter), kind);
  // Vicon's POINT:TYPE_GROUPS pairs each list with its unit's name ("ANGLES", "ANGLE", ...); a list
  // it names beyond the standard six holds model outputs too.
  for (const std::string& name : Strings(bytes, params, "POINT:TYPE_GROUPS")) {
    const std::string group = Upper(name);
    const bool point_parameter = group.starts_with("LABELS") || group.starts_with("DESCRIPTIONS") ||
                                 group == "UNITS" || group.ends_with("_UNITS") || group.ends_with("_SCREEN");
    if (group.empty() || point_parameter || KindOfC3dList(group)) continue;
    add(group, "model output");
  }
  add("MODELED_MARKERS", "model output");  // virtual markers a model computed, where a file lists them
  std::vector<std::string> kinds;
  kinds.reserve(labels.size());
  for (const std::string& label : labels) {
    const auto it = listed.find(WithoutSubject(label));
    kinds.emplace_back(it != listed.end() ? it->second : PlugInGaitPointKind(label));
  }
  return kinds;
}

// SUBJECTS:NAMES with their LABEL_PREFIXES (a missing prefix reads as empty).
std::vector<C3dSubject> ReadSubjects(const Bytes& bytes, const Parameters& params) {
  const std::vector<std::string> names = Strings(bytes, params, "SUBJECTS:NAMES");
  const std::vector<std::string> prefixes = Strings(bytes, params, "SUBJECTS:LABEL_PREFIXES");
  std::vector<C3dSubject> subjects;
  for (size_t i = 0; i < names.size(); ++i)
    if (!names[i].empty()) subjects.push_back({names[i], i < prefixes.size() ? prefixes[i] : std::string()});
  return subjects;
}

// Little-endian writers for the output buffer.
void PutU8(std::string& out, uint8_t v) { out.push_back(static_cast<char>(v)); }
void PutI16(std::string& out, int v) {
  const auto u = static_cast<uint16_t>(v);
  out.push_back(static_cast<char>(u & 0xFF));
  out.push_back(static_cast<char>(u >> 8));
}
void PutF32(std::string& out, float v) {
  const auto bits = std::bit_cast<uint32_t>(v);
  for (int k = 0; k < 4; ++k) out.push_back(static_cast<char>((bits >> (8 * k)) & 0xFF));
}

// One parameter-section entry. `body` is what follows the offset field.
void PutEntry(std::string& out, int id, const std::string& name, const std::string& body, bool last) {
  PutU8(out, static_cast<uint8_t>(name.size()));
  PutU8(out, static_cast<uint8_t>(static_cast<int8_t>(id)));
  out += name;
  PutI16(out, last ? 0 : static_cast<int>(body.size()) + 2);
  out += body;
}

std::string GroupBody(const std::string& description) {
  std::string body;
  PutU8(body, static_cast<uint8_t>(description.size()));
  return body + description;
}

std::string ParameterBody(int type, const std::vector<int>& dims, const std::string& data, const std::string& description) {
  std::string body;
  PutU8(body, static_cast<uint8_t>(static_cast<int8_t>(type)));
  PutU8(body, static_cast<uint8_t>(dims.size()));
  for (int d : dims) PutU8(body, static_cast<uint8_t>(d));
  body += data;
  PutU8(body, static_cast<uint8_t>(description.size()));
  return body + description;
}

std::string Int16Data(int v) {
  std::string s;
  PutI16(s, v);
  return s;
}
std::string FloatData(float v) {
  std::string s;
  PutF32(s, v);
  return s;
}
// A column of fixed-width strings: dims {width, count}.
std::string TextColumn(const std::vector<std::string>& texts, int width) {
  std::string s;
  for (const std::string& t : texts) {
    std::string padded = t.substr(0, static_cast<size_t>(width));
    padded.resize(static_cast<size_t>(width), ' ');
    s += padded;
  }
  return s;
}

}  // namespace

float DecToIeee(const uint8_t b[4]) {
  // VAX F: the 16-bit halves are swapped against IEEE and the exponent is biased by 2 more.
  const uint32_t bits = static_cast<uint32_t>(b[1]) << 24 | static_cast<uint32_t>(b[0]) << 16 |
                        static_cast<uint32_t>(b[3]) << 8 | b[2];
  if ((bits & 0x7F800000u) == 0) return 0.0f;
  return std::bit_cast<float>(bits) / 4.0f;
}

void C3dPoints::Check() const {
  const size_t n = labels.size();
  IRMOCAP_THROW_CHECK(positions_mm.size() == num_frames * n)
      << "C3dPoints: " << positions_mm.size() << " positions for " << num_frames << " frames of " << n << " points";
  IRMOCAP_THROW_CHECK(residuals_mm.empty() || residuals_mm.size() == positions_mm.size())
      << "C3dPoints: residuals_mm must be empty or one per position";
  IRMOCAP_THROW_CHECK(camera_masks.empty() || camera_masks.size() == positions_mm.size())
      << "C3dPoints: camera_masks must be empty or one per position";
  IRMOCAP_THROW_CHECK(rate_hz > 0.0 && std::isfinite(rate_hz)) << "C3dPoints: rate_hz must be positive";
  IRMOCAP_THROW_CHECK(point_kinds.empty() || point_kinds.size() == n)
      << "C3dPoints: point_kinds must be empty or one per label (" << point_kinds.size() << " for " << n << " labels)";
  for (const std::string& kind : point_kinds) {
    const auto kinds = PointKinds();
    IRMOCAP_THROW_CHECK(std::find(kinds.begin(), kinds.end(), kind) != kinds.end())
        << "C3dPoints: unknown point kind '" << kind << "' (marker, angle, force, moment, power, scalar, reaction, "
        << "segment, centre of mass, joint centre or model output)";
  }
}

static C3dPoints ReadC3dUnchecked(const std::filesystem::path& path);

// Whatever goes wrong reading it (memory, a length, a stream) is a FileError naming the file.
C3dPoints ReadC3d(const std::filesystem::path& path) {
  return ReadingFile(path, [&] { return ReadC3dUnchecked(path); });
}

static C3dPoints ReadC3dUnchecked(const std::filesystem::path& path) {
  const std::string file = path.string();
  RequireRegularFile(path, kMaxC3dBytes, "C3D file");
  std::ifstream in(path, std::ios::binary);
  if (!in) IRMOCAP_THROW(FileError) << file << ": cannot open (missing or unreadable)";
  std::vector<uint8_t> data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (data.size() < 2 * kBlock) IRMOCAP_THROW(FileError) << file << ": too short for a C3D file (" << data.size() << " bytes)";
  if (data[1] != 0x50) {
    IRMOCAP_THROW(FileError) << file << ": not a C3D file (byte 2 is " << static_cast<int>(data[1]) << ", not 0x50)";
  }
  const size_t param_start = static_cast<size_t>(std::max<int>(data[0], 1) - 1) * kBlock;
  if (param_start + 4 > data.size()) IRMOCAP_THROW(FileError) << file << ": the parameter section lies beyond the file";
  const uint8_t processor = data[param_start + 3];
  if (processor != kIntel && processor != kDec && processor != kMips) {
    IRMOCAP_THROW(FileError) << file << ": unknown processor type " << static_cast<int>(processor)
                             << " (C3D knows 84 Intel, 85 DEC, 86 MIPS)";
  }
  const Bytes bytes(data, processor, file);
  const size_t param_blocks = std::max<size_t>(data[param_start + 2], 1);
  const Parameters params = ParseParameters(bytes, param_start + 4, std::min(data.size(), param_start + param_blocks * kBlock), file);

  C3dPoints out;
  // Every count and position is checked before it sizes or indexes anything.
  const auto num_points =
      static_cast<size_t>(WholeNumber(bytes, params, "POINT:USED", 0, 65535, file).value_or(bytes.U16(2)));
  const double scale = Number(bytes, params, "POINT:SCALE").value_or(bytes.F32(12));
  if (!std::isfinite(scale) || scale == 0.0) {
    IRMOCAP_THROW(FileError) << file << ": POINT:SCALE is " << scale
                             << "; a non-zero number expected (negative: floating-point data)";
  }
  out.rate_hz = Number(bytes, params, "POINT:RATE").value_or(bytes.F32(20));
  if (!std::isfinite(out.rate_hz) || !(out.rate_hz > 0.0) || out.rate_hz > 1e6) {
    IRMOCAP_THROW(FileError) << file << ": POINT:RATE is " << out.rate_hz << ", not a frame rate (0 to 1e6 Hz)";
  }
  const auto data_start =
      static_cast<size_t>(WholeNumber(bytes, params, "POINT:DATA_START", 0, 65535, file).value_or(bytes.U16(16)));
  if (data_start == 0) IRMOCAP_THROW(FileError) << file << ": no data section (POINT:DATA_START is 0)";
  if ((data_start - 1) * kBlock < param_start + kBlock) {
    IRMOCAP_THROW(FileError) << file << ": POINT:DATA_START is block " << data_start
                             << ", inside the header or the parameter section (which starts at block "
                             << param_start / kBlock + 1 << ")";
  }
  out.first_frame = bytes.U16(6);
  const uint32_t last = bytes.U16(8);
  out.num_frames = last >= out.first_frame ? last - out.first_frame + 1 : 0;
  if (const auto frames = WholeNumber(bytes, params, "POINT:FRAMES", 0, int64_t{1} << 31, file)) {
    const auto stored = static_cast<size_t>(*frames);
    if (stored > out.num_frames) out.num_frames = stored;  // the header's 16 bits overflowed
  }
  const size_t analog_per_frame = bytes.U16(4);

  out.labels = Strings(bytes, params, "POINT:LABELS");
  const std::vector<std::string> more = Strings(bytes, params, "POINT:LABELS2");
  out.labels.insert(out.labels.end(), more.begin(), more.end());
  out.labels.resize(num_points);
  for (size_t i = 0; i < num_points; ++i)
    if (out.labels[i].empty()) out.labels[i] = "point" + std::to_string(i + 1);
  out.point_kinds = ReadPointKinds(bytes, params, out.labels);
  out.subjects = ReadSubjects(bytes, params);
  out.descriptions = Strings(bytes, params, "POINT:DESCRIPTIONS");
  out.descriptions.resize(num_points);
  const std::vector<std::string> units = Strings(bytes, params, "POINT:UNITS");
  out.units = units.empty() || units[0].empty() ? "mm" : units[0];
  double to_mm = 1.0;
  const std::string unit = Upper(out.units);
  if (unit == "M") to_mm = 1000.0;
  else if (unit == "CM") to_mm = 10.0;
  else if (unit != "MM") IRMOCAP_THROW(FileError) << file << ": POINT:UNITS is '" << out.units << "'; mm, cm or m expected";

  const bool is_float = scale < 0.0;
  const double abs_scale = std::abs(scale);
  const size_t value_size = is_float ? 4 : 2;
  const size_t frame_bytes = (num_points * 4 + analog_per_frame) * value_size;
  const size_t begin = (data_start - 1) * kBlock;
  bytes.Need(begin, frame_bytes * out.num_frames, "the 3D data");
  const size_t total = out.num_frames * num_points;
  out.positions_mm.resize(total);
  out.residuals_mm.resize(total);
  out.camera_masks.resize(total);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (size_t f = 0; f < out.num_frames; ++f) {
    for (size_t p = 0; p < num_points; ++p) {
      const size_t at = begin + f * frame_bytes + p * 4 * value_size;
      double xyz[3];
      int residual_steps, mask;
      // The fourth value: negative for a missing marker, else an integer (stored as a float in
      // the floating-point format) with the residual in steps of |scale| above bit 8 and the
      // camera mask in bits 0-6 -- as ezc3d and the lab systems read and write it.
      double fourth;
      if (is_float) {
        for (int k = 0; k < 3; ++k) xyz[k] = bytes.F32(at + 4 * static_cast<size_t>(k));
        fourth = bytes.F32(at + 12);
      } else {
        for (int k = 0; k < 3; ++k) xyz[k] = bytes.I16(at + 2 * static_cast<size_t>(k)) * abs_scale;
        fourth = bytes.I16(at + 6);
      }
      // Beyond int's range the word is no residual (and converting it would be undefined): missing.
      const auto bits = fourth < 0.0 || !(fourth <= 2147483647.0) ? -1 : static_cast<int>(fourth);
      residual_steps = bits < 0 ? -1 : bits >> 8;
      mask = bits < 0 ? 0 : bits & 0x7F;
      const size_t i = f * num_points + p;
      const bool zeros = xyz[0] == 0.0 && xyz[1] == 0.0 && xyz[2] == 0.0;
      if (residual_steps < 0 || zeros || !std::isfinite(xyz[0] + xyz[1] + xyz[2])) {
        out.positions_mm[i] = Vec3d(nan);
        out.residuals_mm[i] = -1.0f;
        out.camera_masks[i] = 0;
        continue;
      }
      out.positions_mm[i] = Vec3d(xyz[0], xyz[1], xyz[2]) * to_mm;
      out.residuals_mm[i] = static_cast<float>(residual_steps * abs_scale * to_mm);
      out.camera_masks[i] = static_cast<uint8_t>(mask);
    }
  }
  MarkModelOutputsByShape(out.labels, out.positions_mm, &out.point_kinds);
  return out;
}

void WriteC3d(const std::filesystem::path& path, const C3dPoints& points, const C3dWriteOptions& options) {
  points.Check();
  RefuseOverwrite(path, options.overwrite);
  const size_t n = points.NumPoints();
  IRMOCAP_THROW_CHECK(n <= 255 * 255) << "WriteC3d: too many points";
  IRMOCAP_THROW_CHECK(points.num_frames >= 1 && points.num_frames <= 65535)
      << "WriteC3d: " << points.num_frames << " frames; a C3D header holds 1 to 65535";
  // The header's first and last frame numbers are 16 bits: refuse what would be read back wrong.
  const uint64_t last_frame = uint64_t{points.first_frame} + points.num_frames - 1;
  IRMOCAP_THROW_CHECK(points.first_frame >= 1 && last_frame <= 65535)
      << "WriteC3d: frames " << points.first_frame << " to " << last_frame
      << "; a C3D header numbers frames from 1 to 65535: number them from 1 (first_frame = 1)";
  constexpr float kScale = -0.1f;  // floating point; residuals in steps of 0.1 mm
  int label_width = 4;
  for (const std::string& l : points.labels) label_width = std::max(label_width, static_cast<int>(l.size()));
  IRMOCAP_THROW_CHECK(label_width <= 255) << "WriteC3d: a label longer than 255 characters";
  // The label columns: C3D dimensions are bytes, so at most 255 labels per parameter.
  auto column = [&](const std::vector<std::string>& all, size_t from) {
    return std::vector<std::string>(all.begin() + static_cast<std::ptrdiff_t>(std::min(all.size(), from)),
                                    all.begin() + static_cast<std::ptrdiff_t>(std::min(all.size(), from + 255)));
  };
  std::vector<std::string> descriptions = points.descriptions;
  descriptions.resize(n);
  // Descriptions: 32 characters wide as usual, wider where one is longer (C3D holds up to 255).
  int description_width = 32;
  for (size_t i = 0; i < n; ++i) {
    IRMOCAP_THROW_CHECK(descriptions[i].size() <= 255)
        << "WriteC3d: the description of '" << points.labels[i] << "' is " << descriptions[i].size()
        << " characters; C3D holds at most 255";
    description_width = std::max(description_width, static_cast<int>(descriptions[i].size()));
  }

  // Parameter section: POINT and ANALOG; DATA_START is patched once the size is known.
  auto section = [&](int data_start) {
    std::string entries;
    struct Entry {
      int id;
      std::string name, body;
    };
    std::vector<Entry> list;
    list.push_back({-1, "POINT", GroupBody("3D points")});
    list.push_back({1, "USED", ParameterBody(2, {}, Int16Data(static_cast<int>(n)), "number of points")});
    list.push_back({1, "SCALE", ParameterBody(4, {}, FloatData(kScale), "negative: floating point")});
    list.push_back({1, "RATE", ParameterBody(4, {}, FloatData(static_cast<float>(points.rate_hz)), "frames per second")});
    list.push_back({1, "DATA_START", ParameterBody(2, {}, Int16Data(data_start), "first block of the data")});
    list.push_back({1, "FRAMES", ParameterBody(2, {}, Int16Data(static_cast<int>(static_cast<int16_t>(points.num_frames))),
                                               "number of frames")});
    for (size_t from = 0, k = 0; from < std::max<size_t>(n, 1); from += 255, ++k) {
      const auto labels = column(points.labels, from);
      const auto descs = column(descriptions, from);
      const std::string suffix = k == 0 ? "" : std::to_string(k + 1);
      list.push_back({1, "LABELS" + suffix,
                      ParameterBody(-1, {label_width, static_cast<int>(labels.size())}, TextColumn(labels, label_width),
                                    "point labels")});
      list.push_back({1, "DESCRIPTIONS" + suffix,
                      ParameterBody(-1, {description_width, static_cast<int>(descs.size())},
                                    TextColumn(descs, description_width), "point descriptions")});
    }
    list.push_back({1, "UNITS", ParameterBody(-1, {2}, "mm", "length unit")});
    // The model outputs' lists, and POINT:TYPE_GROUPS naming them (list, unit name), as Vicon writes them.
    std::vector<std::string> type_groups;
    for (std::string_view kind : PointKinds()) {
      const auto c3d_list = C3dListOf(kind);
      if (!c3d_list) continue;
      std::vector<std::string> listed;
      for (size_t i = 0; i < points.point_kinds.size(); ++i)
        if (points.point_kinds[i] == kind) listed.push_back(points.labels[i]);
      if (listed.empty()) continue;
      IRMOCAP_THROW_CHECK(listed.size() <= 255)
          << "WriteC3d: " << listed.size() << " points of kind " << kind << "; a C3D list holds at most 255";
      list.push_back({1, std::string(c3d_list->parameter),
                      ParameterBody(-1, {label_width, static_cast<int>(listed.size())}, TextColumn(listed, label_width),
                                    std::string(kind) + " outputs")});
      type_groups.emplace_back(c3d_list->parameter);
      type_groups.emplace_back(c3d_list->type_name);
    }
    if (!type_groups.empty()) {
      constexpr int kWidth = 9;  // "REACTIONS"
      list.push_back({1, "TYPE_GROUPS", ParameterBody(-1, {kWidth, static_cast<int>(type_groups.size())},
                                                      TextColumn(type_groups, kWidth), "lists of model outputs")});
    }
    list.push_back({-2, "ANALOG", GroupBody("analog data")});
    list.push_back({2, "USED", ParameterBody(2, {}, Int16Data(0), "no analog channels")});
    list.push_back({2, "RATE", ParameterBody(4, {}, FloatData(static_cast<float>(points.rate_hz)), "samples per second")});
    for (size_t i = 0; i < list.size(); ++i) PutEntry(entries, list[i].id, list[i].name, list[i].body, i + 1 == list.size());
    return entries;
  };
  const size_t entries_size = section(0).size() + 4;
  const int param_blocks = static_cast<int>((entries_size + kBlock - 1) / kBlock);
  const int data_start = 2 + param_blocks;

  std::string out;
  out.reserve(static_cast<size_t>(data_start - 1) * kBlock + points.num_frames * n * 16);
  // Header (block 1).
  PutU8(out, 2);
  PutU8(out, 0x50);
  PutI16(out, static_cast<int>(n));
  PutI16(out, 0);                                          // analog values per frame
  PutI16(out, static_cast<int>(points.first_frame));
  PutI16(out, static_cast<int>(points.first_frame + points.num_frames - 1));
  PutI16(out, 10);                                         // max interpolation gap
  PutF32(out, kScale);
  PutI16(out, data_start);
  PutI16(out, 0);                                          // analog samples per frame
  PutF32(out, static_cast<float>(points.rate_hz));
  out.resize(kBlock, '\0');
  // Parameter section (blocks 2 ..).
  PutU8(out, 1);
  PutU8(out, 0x50);
  PutU8(out, static_cast<uint8_t>(param_blocks));
  PutU8(out, kIntel);
  out += section(data_start);
  out.resize(static_cast<size_t>(data_start - 1) * kBlock, '\0');
  // Data: x, y, z, then residual (steps of 0.1 mm) << 8 | camera mask, as a float.
  for (size_t f = 0; f < points.num_frames; ++f) {
    for (size_t p = 0; p < n; ++p) {
      const size_t i = f * n + p;
      const Vec3d& x = points.positions_mm[i];
      const bool invalid = !std::isfinite(x.x) || !std::isfinite(x.y) || !std::isfinite(x.z) ||
                           (!points.residuals_mm.empty() && points.residuals_mm[i] < 0.0f);
      if (invalid) {
        for (int k = 0; k < 3; ++k) PutF32(out, 0.0f);
        PutF32(out, -1.0f);  // the missing-marker value
        continue;
      }
      for (int k = 0; k < 3; ++k) PutF32(out, static_cast<float>(x[k]));
      const float residual = points.residuals_mm.empty() ? 0.0f : points.residuals_mm[i];
      // A measured point's residual never rounds to 0, which C3D reserves for computed points.
      const int min_steps = residual > 0.0f ? 1 : 0;
      const int steps = std::clamp(static_cast<int>(std::lround(residual / -kScale)), min_steps, 65535);
      const int mask = points.camera_masks.empty() ? 0 : (points.camera_masks[i] & 0x7F);
      PutF32(out, static_cast<float>(steps << 8 | mask));
    }
  }
  WriteFileAtomically(path, out);
}

}  // namespace irmocap
