#pragma once
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>

namespace irmocap {

// Writes `contents` to `path` so that readers see either the old file or the complete new one:
// write a temporary file beside it, flush it to disk, then rename it over `path`.
// Throws FileError naming the path when any step fails (the temporary is removed).
void WriteFileAtomically(const std::filesystem::path& path, std::string_view contents);

// Creates a new temporary file beside `path` ("<path>.tmp-XXXXXX", a random name opened with
// O_EXCL, so a planted file or symlink of that name is never written through), mode 0644.
// Returns its descriptor and name; throws FileError naming `path`.
std::pair<int, std::filesystem::path> CreateTemporaryBeside(const std::filesystem::path& path);

// Reads a whole file; throws FileError naming the path if it cannot be read.
std::string ReadFileToString(const std::filesystem::path& path);

}  // namespace irmocap
