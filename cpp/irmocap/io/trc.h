#pragma once
// TRC (Motion Analysis' track row column text format, read by OpenSim, Cortex, MotionBuilder):
// labelled 3D markers, one tab-separated row per frame. Missing samples are empty fields.
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "irmocap/io/marker_trajectories.h"

namespace irmocap {

struct TrcData : MarkerTrajectories {
  double camera_rate_hz = 0.0;  // 0: the data rate
  std::string units = "mm";     // as stored; positions are always in mm
  void Check() const { MarkerTrajectories::Check("TrcData", "\t\n\r"); }  // throws std::invalid_argument
};

// Throws FileError naming the file, the line and what is wrong.
TrcData ReadTrc(const std::filesystem::path& path);
// Atomic; refuses to overwrite unless `overwrite`. Writes millimetres with 5 decimals.
void WriteTrc(const std::filesystem::path& path, const TrcData& data, bool overwrite = false);

// The pieces, for the streaming writer: the header (labels, rates, frame count) and one frame's row.
std::string TrcHeader(const std::string& file_name, const MarkerTrajectories& data, size_t num_frames,
                      double camera_rate_hz = 0.0);
void AppendTrcRow(std::string& out, uint32_t first_frame, double rate_hz, size_t frame, std::span<const Vec3d> positions);

}  // namespace irmocap
