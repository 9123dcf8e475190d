#include "irmocap/util/atomic_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include "irmocap/util/check.h"
#include "../test_temp.h"

namespace irmocap {
namespace {

TEST(AtomicFile, WritesAndReplacesWithoutLeavingTemporaries) {
  const auto folder = FreshTestFolder("atomic");
  const auto path = folder / "x.toml";
  WriteFileAtomically(path, "one");
  WriteFileAtomically(path, "two");
  EXPECT_EQ(ReadFileToString(path), "two");
  size_t files = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(folder)) ++files;
  EXPECT_EQ(files, 1u);
  std::filesystem::remove_all(folder);
}

TEST(AtomicFile, ErrorsNameThePath) {
  try {
    WriteFileAtomically("/nonexistent-folder/x.toml", "x");
    FAIL();
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-folder/x.toml"), std::string::npos);
  }
  EXPECT_THROW(ReadFileToString("/nonexistent-folder/y"), FileError);
}

}  // namespace
}  // namespace irmocap
