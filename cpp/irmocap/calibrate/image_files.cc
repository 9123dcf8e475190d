#include "irmocap/calibrate/image_files.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "irmocap/util/check.h"
#include "irmocap/util/regular_file.h"

namespace irmocap {

std::vector<std::filesystem::path> ListImageFiles(const std::filesystem::path& folder) {
  std::error_code error;
  if (!std::filesystem::is_directory(folder, error)) {
    IRMOCAP_THROW(FileError) << folder.string() << ": folder not found (expected a folder of board images)";
  }
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) {
    if (!entry.is_regular_file()) continue;
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" || ext == ".tiff" ||
        ext == ".pgm") {
      files.push_back(entry.path());
    }
  }
  if (files.empty()) {
    IRMOCAP_THROW(FileError) << folder.string() << ": no images (.png, .jpg, .bmp, .tif, .pgm) in this folder";
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<FrameBuffer> ReadGreyImages(const std::vector<std::filesystem::path>& paths) {
  std::vector<FrameBuffer> images;
  images.reserve(paths.size());
  for (const auto& path : paths) {
    RequireRegularFile(path, UINT64_MAX, "image");
    const cv::Mat mat = cv::imread(path.string(), cv::IMREAD_GRAYSCALE);
    if (mat.empty() || mat.type() != CV_8UC1) {
      IRMOCAP_THROW(FileError) << path.string()
                               << ": cannot be read as an image (not an image, truncated, or an unsupported format)";
    }
    FrameBuffer& image = images.emplace_back(mat.cols, mat.rows);
    for (int y = 0; y < mat.rows; ++y) std::memcpy(image.data() + static_cast<size_t>(y) * mat.cols, mat.ptr(y), static_cast<size_t>(mat.cols));
  }
  return images;
}

void WriteGreyImage(const std::filesystem::path& path, const ImageView& image) {
  IRMOCAP_THROW_CHECK(!image.empty() && image.width > 0 && image.height > 0) << "cannot write an empty image";
  const cv::Mat mat(image.height, image.width, CV_8UC1, const_cast<uint8_t*>(image.data), static_cast<size_t>(image.stride));
  bool written = false;
  try {
    written = cv::imwrite(path.string(), mat);
  } catch (const cv::Exception& e) {
    IRMOCAP_THROW(FileError) << path.string() << ": cannot write the image (" << e.err << ")";
  }
  if (!written) IRMOCAP_THROW(FileError) << path.string() << ": cannot write the image (check the folder and extension)";
}

std::vector<uint8_t> EncodeGreyImage(const ImageView& image, const std::string& format, int jpeg_quality) {
  IRMOCAP_THROW_CHECK(!image.empty() && image.width > 0 && image.height > 0) << "cannot encode an empty image";
  IRMOCAP_THROW_CHECK(format == ".jpg" || format == ".png")
      << "image format '" << format << "': use \".jpg\" or \".png\"";
  IRMOCAP_THROW_CHECK(jpeg_quality >= 1 && jpeg_quality <= 100) << "JPEG quality " << jpeg_quality << ": use 1-100";
  const cv::Mat mat(image.height, image.width, CV_8UC1, const_cast<uint8_t*>(image.data), static_cast<size_t>(image.stride));
  std::vector<uint8_t> bytes;
  const std::vector<int> params = format == ".jpg" ? std::vector<int>{cv::IMWRITE_JPEG_QUALITY, jpeg_quality}
                                                   : std::vector<int>{cv::IMWRITE_PNG_COMPRESSION, 1};
  IRMOCAP_CHECK(cv::imencode(format, mat, bytes, params)) << "OpenCV could not encode a " << format << " image";
  return bytes;
}

}  // namespace irmocap
