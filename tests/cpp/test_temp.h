#pragma once

// Files the C++ tests write go into one folder per test process under the system's temp
// directory, removed when the process ends: a test run leaves nothing behind in /tmp, and two
// runs at once (ctest -j, two checkouts) never share a file.

#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>

namespace irmocap {

// This process' folder, created on first use and removed (with everything in it) at exit.
inline const std::filesystem::path& TestTempFolder() {
  struct RemovedAtExit {
    std::filesystem::path path;
    ~RemovedAtExit() {
      std::error_code ignored;  // a test that already removed it, or a file still open elsewhere
      std::filesystem::remove_all(path, ignored);
    }
  };
  static const RemovedAtExit folder{[] {
    auto path = std::filesystem::temp_directory_path() / ("irmocap_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(path);
    return path;
  }()};
  return folder.path;
}

// A file (or folder) name inside this process' folder; nothing is created.
inline std::filesystem::path TestTempPath(const std::string& name) { return TestTempFolder() / name; }

// An empty folder of that name inside this process' folder (emptied if an earlier test used it).
inline std::filesystem::path FreshTestFolder(const std::string& name) {
  const auto path = TestTempPath(name);
  std::filesystem::remove_all(path);
  std::filesystem::create_directories(path);
  return path;
}

}  // namespace irmocap
