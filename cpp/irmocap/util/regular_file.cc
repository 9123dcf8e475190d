#include "irmocap/util/regular_file.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>

#include "irmocap/util/check.h"

namespace irmocap {
namespace {

const char* Kind(mode_t mode) {
  if (S_ISDIR(mode)) return "a folder";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISCHR(mode) || S_ISBLK(mode)) return "a device";
  return "not a regular file";
}

}  // namespace

uint64_t RequireRegularFile(const std::filesystem::path& path, uint64_t max_bytes, std::string_view what) {
  struct stat info {};
  if (::stat(path.c_str(), &info) != 0) {
    const int err = errno;
    if (err == ENOENT || err == ENOTDIR) IRMOCAP_THROW(FileError) << path.string() << ": file not found";
    IRMOCAP_THROW(FileError) << path.string() << ": cannot read (" << std::strerror(err) << ")";
  }
  if (!S_ISREG(info.st_mode)) {
    IRMOCAP_THROW(FileError) << path.string() << ": is " << Kind(info.st_mode) << ", not a regular file: give the "
                             << what << " itself";
  }
  const auto size = static_cast<uint64_t>(info.st_size);
  if (size > max_bytes) {
    IRMOCAP_THROW(FileError) << path.string() << ": " << size << " bytes; a " << what << " is at most " << max_bytes
                             << " bytes";
  }
  return size;
}

}  // namespace irmocap
