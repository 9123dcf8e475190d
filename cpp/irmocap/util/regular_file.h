#pragma once
// Files we read must be regular files: a FIFO blocks the reader forever, a directory reports
// a size of 2^63 to the allocator, a device never ends.
#include <cstdint>
#include <filesystem>
#include <string_view>

namespace irmocap {

// The size of `path` in bytes. Throws FileError naming the path when it does not exist, is not
// a regular file (directory, FIFO, socket, device; symlinks are followed) or is larger than
// `max_bytes` (then saying what `what` is and the limit).
uint64_t RequireRegularFile(const std::filesystem::path& path, uint64_t max_bytes = UINT64_MAX,
                            std::string_view what = "file");

}  // namespace irmocap
