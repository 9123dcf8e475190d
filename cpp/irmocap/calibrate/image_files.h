#pragma once
// Calibration images on disk: a folder of PNGs (or a list of files) read as 8-bit grey.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "irmocap/source/frame.h"

namespace irmocap {

// The image files of `folder` (.png .jpg .jpeg .bmp .tif .tiff .pgm, any case), sorted by name.
// FileError if the folder does not exist or holds no images.
std::vector<std::filesystem::path> ListImageFiles(const std::filesystem::path& folder);

// Reads each file as 8-bit grey (colour images are converted). FileError naming the file if one
// is missing or cannot be decoded.
std::vector<FrameBuffer> ReadGreyImages(const std::vector<std::filesystem::path>& paths);

// Writes an 8-bit grey image as PNG (the format follows the extension). FileError on failure.
void WriteGreyImage(const std::filesystem::path& path, const ImageView& image);

// Encodes an 8-bit grey image in memory, e.g. for a browser: ".jpg" (quality 1-100) or ".png".
// std::invalid_argument for an empty image, an unknown format or a quality outside 1-100.
std::vector<uint8_t> EncodeGreyImage(const ImageView& image, const std::string& format, int jpeg_quality = 80);

}  // namespace irmocap
