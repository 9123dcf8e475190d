#pragma once
// A recorded session folder (ARCHITECTURE.md):
//   session.toml   format = "irmocap.session/1", cameras, fps, frame_count, rig
//                  optional [video] table: camera name -> video file (lossless, e.g. FFV1/MKV)
//   rig.toml
//   frames.csv     header frame,<cam>_t_ns,...; one row per frame set (mid-exposure times)
//   <cam>/000000.png ...   8-bit grey PNG per frame (when the camera has no video file)
// Written by the Recorder (recorder.h), optional for readers:
//   session.toml [recording]   dropped_frames = N (rows of dropped.csv), dropped = "dropped.csv",
//                              stopped = "why the recording ended early" (absent: it ended normally)
//   dropped.csv    recorded_frame,source_frame,camera,reason   one row per frame (or camera image)
//                  that was not recorded as captured; recorded_frame is the frame it came before
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "irmocap/camera/rig.h"

namespace irmocap {

struct SessionInfo {
  std::filesystem::path folder;
  std::vector<std::string> cameras;  // order of frames.csv columns and of FrameSet::frames
  double fps = 0.0;
  uint64_t frame_count = 0;
  std::string rig_file = "rig.toml";       // relative to the folder
  std::map<std::string, std::string> video;  // camera -> video file (relative); absent: PNG folder
  std::string truth_folder;                // simulator ground truth, relative; empty if none
  std::vector<std::vector<int64_t>> timestamps_ns;  // [frame][camera]
  // [frame][camera]: CRC-32 of each image's pixels as recorded (frames.csv `<camera>_crc32`,
  // image_checksum.h); empty for folders written before checksums (nothing is checked then).
  std::vector<std::vector<uint32_t>> image_crc32;
  // [recording]: what a recorder could not record (dropped.csv rows) and why it stopped early.
  uint64_t dropped_frames = 0;
  std::string dropped_file;  // relative; empty if none
  std::string stopped;       // empty: the recording ended normally
  // The camera images dropped.csv lists as no_image (the camera delivered nothing; the recorder
  // stored a black image): sorted (frame, camera). The replay delivers them as missing.
  std::vector<std::pair<uint64_t, size_t>> blank_images;

  bool IsBlank(uint64_t frame, size_t camera) const {
    return std::binary_search(blank_images.begin(), blank_images.end(), std::pair{frame, camera});
  }

  // Reads session.toml and frames.csv; throws FileError naming the file and the problem.
  static SessionInfo Load(const std::filesystem::path& folder);
  // Loads the rig and checks that every session camera is in it (names and image sizes are
  // checked against the images when they are read).
  Rig LoadRig() const;
  std::filesystem::path ImagePath(size_t camera, uint64_t frame) const;
  std::string SessionToml() const;
  std::string FramesCsv() const;
};

}  // namespace irmocap
