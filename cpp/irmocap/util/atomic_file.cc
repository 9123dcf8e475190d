#include "irmocap/util/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "irmocap/util/check.h"
#include "irmocap/util/regular_file.h"

namespace irmocap {

std::pair<int, std::filesystem::path> CreateTemporaryBeside(const std::filesystem::path& path) {
  std::string name = path.string() + ".tmp-XXXXXX";
  const int fd = ::mkostemp(name.data(), O_CLOEXEC);  // O_CREAT | O_EXCL with a random name
  if (fd < 0) {
    IRMOCAP_THROW(FileError) << path.string() << ": cannot create a temporary file (" << std::strerror(errno)
                             << "); check that the folder exists and is writable";
  }
  ::fchmod(fd, 0644);  // mkostemp makes it 0600; the result is an ordinary file
  return {fd, std::filesystem::path(name)};
}

void WriteFileAtomically(const std::filesystem::path& path, std::string_view contents) {
  auto created = CreateTemporaryBeside(path);
  const int fd = created.first;
  const std::filesystem::path temp = created.second;
  size_t written = 0;
  while (written < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + written, contents.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      ::unlink(temp.c_str());
      IRMOCAP_THROW(FileError) << path.string() << ": write failed (" << std::strerror(err) << ")";
    }
    written += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const int err = errno;
    ::unlink(temp.c_str());
    IRMOCAP_THROW(FileError) << path.string() << ": flushing to disk failed (" << std::strerror(err) << ")";
  }
  if (::rename(temp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(temp.c_str());
    IRMOCAP_THROW(FileError) << path.string() << ": rename into place failed (" << std::strerror(err) << ")";
  }
}

std::string ReadFileToString(const std::filesystem::path& path) {
  RequireRegularFile(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    IRMOCAP_THROW(FileError) << path.string() << ": cannot open file (" << std::strerror(errno) << ")";
  }
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

}  // namespace irmocap
