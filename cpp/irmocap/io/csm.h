#pragma once
// CSM: 3ds max character studio's marker file (ASCII), read by 3ds max, MotionBuilder and assimp.
//   $Filename, $Date, $Time, $Actor, $Comments, $FirstFrame, $LastFrame, $Spline, $Rate,
//   $Order   <the labels, space separated>
//   $Points  one line per frame: the frame number, then x y z per label (mm); a missing sample
//            is the word DROPOUT.
#include <filesystem>
#include <span>
#include <string>

#include "irmocap/io/marker_trajectories.h"

namespace irmocap {

// Atomic (temporary file + rename); refuses to overwrite unless asked. Throws FileError.
void WriteCsm(const std::filesystem::path& path, const MarkerTrajectories& data, bool overwrite = false);
// Throws FileError naming the file, the line and what is wrong.
MarkerTrajectories ReadCsm(const std::filesystem::path& path);

// The pieces, for the streaming writer.
std::string CsmHeader(const std::string& file_name, const MarkerTrajectories& data, size_t num_frames);
void AppendCsmRow(std::string& out, uint64_t frame_number, std::span<const Vec3d> positions);

}  // namespace irmocap
