#pragma once
// A fast writer of standard 8-bit grey PNG files, for the recorder: the image is deflated with
// libdeflate (level 1 compresses the simulator's noisy dark mocap images ~2.4:1 at ~150 MB/s per
// core here, several times faster than zlib/OpenCV's PNG at the same ratio; level 0 stores the
// rows uncompressed at memory speed, still a valid PNG). Any PNG reader (OpenCV, the replay
// source) reads the files. Rows use PNG filter 0 (none): with sensor noise on a dark background
// the raw values compress better than differences (measured; see BENCHMARKS.md section 10).
//
// No allocation after the first image of a size: the filtered rows and the compressed bytes live
// in buffers the writer keeps. Not thread-safe: one writer per thread.
#include <cstdint>
#include <string>
#include <vector>

#include "irmocap/source/frame.h"

struct libdeflate_compressor;

namespace irmocap {

class PngWriter {
 public:
  PngWriter();
  ~PngWriter();
  PngWriter(const PngWriter&) = delete;
  PngWriter& operator=(const PngWriter&) = delete;

  // Encodes `image` at `level` (0 = stored, 1..12 = libdeflate levels) and writes it to `path`
  // (a C string: no allocation). Throws FileError naming the file and the system's reason
  // (e.g. "No space left on device"); a partly written file is removed.
  // Returns the file's size in bytes.
  size_t Write(const char* path, const ImageView& image, int level);
  // The encoded PNG file of `image` (a copy, for tests).
  std::vector<uint8_t> Encode(const ImageView& image, int level);

 private:
  size_t EncodeInto(const ImageView& image, int level);  // returns the PNG size in encoded_
  libdeflate_compressor* Compressor(int level);

  std::vector<libdeflate_compressor*> compressors_;  // by level, made on first use
  std::vector<uint8_t> rows_;     // filter byte + pixels per row
  std::vector<uint8_t> encoded_;  // the whole PNG file
};

}  // namespace irmocap
