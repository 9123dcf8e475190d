#pragma once
// C3D (https://www.c3d.org), the biomechanics standard for 3D marker data: read and write the
// POINT data (labelled 3D markers with residuals and camera masks). Reading understands every
// processor type (Intel, DEC, MIPS) and both the integer and the floating-point formats;
// writing uses Intel floating point. Analog data is skipped on reading and not written.
//
// Invalid samples: a negative residual word (or, as some writers do, all-zero coordinates) marks
// a marker not seen; it reads as NaN with residual -1. Otherwise a sample's fourth value is
// residual (in steps of |POINT:SCALE|) << 8 | camera mask, as ezc3d reads and writes it.
// Writing: residuals in steps of 0.1 mm (POINT:SCALE -0.1); a residual of exactly 0 means a computed
// point (C3D's convention), so a measured one is written as at least one step.
//
// Model outputs (point_kinds.h): reading tells each point's kind from the file's POINT:ANGLES,
// FORCES, MOMENTS, POWERS, SCALARS, REACTIONS and the further lists POINT:TYPE_GROUPS names, then
// from Plug-in-Gait's output names; POINT:MODELED_MARKERS (a model's virtual markers) are model
// outputs too. Writing lists the points of those six kinds in their POINT
// parameter and POINT:TYPE_GROUPS, as Vicon Nexus does; other outputs (segment points, ...) are
// written as points whose names say what they are.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "irmocap/geometry/types.h"

namespace irmocap {

// One subject of a Vicon trial (SUBJECTS:NAMES and LABEL_PREFIXES): a person or a prop ("Stick").
// Its points' labels start with `label_prefix` ("Reed:LASI") when the file uses prefixes; Nexus
// writes an empty prefix otherwise.
struct C3dSubject {
  std::string name;
  std::string label_prefix;
};

struct C3dPoints {
  double rate_hz = 0.0;
  uint32_t first_frame = 1;            // as stored (C3D counts from 1)
  std::vector<std::string> labels;     // POINT:LABELS (trailing blanks removed)
  std::vector<std::string> descriptions;
  std::string units = "mm";            // POINT:UNITS as stored; positions are always in mm
  size_t num_frames = 0;
  // [frame * labels.size() + point]
  std::vector<Vec3d> positions_mm;     // NaN where invalid
  std::vector<float> residuals_mm;     // -1 where invalid
  std::vector<uint8_t> camera_masks;   // which of up to 7 cameras saw it (bit per camera)
  // Per label, one of PointKinds(): "marker", or which model output it is ("angle", "segment", ...).
  // Reading fills it; writing takes it empty (every point a marker) or one per label.
  std::vector<std::string> point_kinds;
  // The SUBJECTS group as read (empty when the file has none); not written.
  std::vector<C3dSubject> subjects;

  size_t NumPoints() const { return labels.size(); }
  const Vec3d& At(size_t frame, size_t point) const { return positions_mm[frame * labels.size() + point]; }
  // Throws std::invalid_argument when the arrays do not match the labels and frames.
  void Check() const;
};

// Throws FileError naming the file and what is wrong (not a C3D file, truncated, unsupported).
C3dPoints ReadC3d(const std::filesystem::path& path);

struct C3dWriteOptions {
  bool overwrite = false;  // an existing file is refused unless set
};
// Atomic (temporary file + rename). Positions in mm; NaN positions (or negative residuals) are
// written as invalid. Throws FileError (exists, disk full, permission) or std::invalid_argument.
void WriteC3d(const std::filesystem::path& path, const C3dPoints& points, const C3dWriteOptions& options = {});

// DEC (VAX F) float, as stored in a C3D file from a DEC processor, to an IEEE float.
float DecToIeee(const uint8_t bytes[4]);

}  // namespace irmocap
