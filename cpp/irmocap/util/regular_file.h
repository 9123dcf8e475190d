#pragma once
// Files we read must be regular files: a FIFO blocks the reader forever, a directory reports
// a size of 2^63 to the allocator, a device never ends.
#include <cstdint>
#include <exception>
#include <filesystem>
#include <new>
#include <string>
#include <string_view>

#include "irmocap/util/check.h"

namespace irmocap {

// The size of `path` in bytes. Throws FileError naming the path when it does not exist, is not
// a regular file (directory, FIFO, socket, device; symlinks are followed) or is larger than
// `max_bytes` (then saying what `what` is and the limit).
uint64_t RequireRegularFile(const std::filesystem::path& path, uint64_t max_bytes = UINT64_MAX,
                            std::string_view what = "file");

// Runs `read` (a reader of `path`) and turns what is not a FileError -- a failed allocation, a
// length or stream error, a value refused deep inside -- into a FileError that names the file,
// so that every reader fails one way.
template <typename Read>
auto ReadingFile(const std::filesystem::path& path, Read&& read) -> decltype(read()) {
  try {
    return read();
  } catch (const FileError&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw FileError(path.string() + ": too large to read into memory (or a count in it is wrong)");
  } catch (const std::exception& e) {
    throw FileError(path.string() + ": " + e.what());
  }
}

}  // namespace irmocap
