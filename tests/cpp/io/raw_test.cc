#include "irmocap/io/raw.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "irmocap/util/check.h"
#include "../test_temp.h"

namespace irmocap {
namespace {

std::filesystem::path Temp(const std::string& name) {
  return TestTempPath(name);
}

// `count` records with known joints; record 1 has no left wrist.
std::vector<Skeleton> Records(size_t count) {
  std::vector<Skeleton> records(count);
  for (size_t r = 0; r < count; ++r)
    for (size_t j = 0; j < kNumJoints; ++j) records[r].Set(static_cast<Joint>(j), Vec3d(r * 100.0 + j, -1.5 * j, 1000.25));
  records[1].Unset(Joint::kLWrist);
  return records;
}

TEST(Raw, TheFileExplainsItselfAndReadsBack) {
  const std::vector<Skeleton> records = Records(3);
  const auto path = Temp("take.raw");
  std::filesystem::remove(path);
  WriteRaw(path, records, RawWriteOptions{.rate_hz = 100.0});
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  const std::string s = text.str();
  EXPECT_NE(s.find("#   1 skullbase"), std::string::npos);
  EXPECT_NE(s.find("#   20 r_metatarsal"), std::string::npos);
  EXPECT_NE(s.find("\n3\n"), std::string::npos) << "the record count comes first";
  EXPECT_NE(s.find("nan nan nan"), std::string::npos);
  const std::vector<Skeleton> read = ReadRaw(path);
  ASSERT_EQ(read.size(), 3u);
  EXPECT_FALSE(read[1].IsSet(Joint::kLWrist));
  EXPECT_EQ(*read[2].Get(Joint::kRMetatarsal), Vec3d(219.0, -28.5, 1000.25));
  EXPECT_THROW(WriteRaw(path, records), FileError) << "refuses to overwrite";
  // Truncated: a record is cut.
  std::ofstream(path, std::ios::trunc) << s.substr(0, s.size() - 30);
  EXPECT_THROW(ReadRaw(path), FileError);
  std::filesystem::remove(path);
}

// The thesis' layout, byte for byte (tests/data/golden_take.raw, checked by hand against thesis
// §5.5.4: a header comment explaining the format, the record count as the first data line, one
// "x y z" line per joint in the documented order).
TEST(Raw, MatchesTheGoldenFile) {
  const std::vector<Skeleton> records = Records(2);
  const auto path = Temp("golden.raw");
  std::filesystem::remove(path);
  WriteRaw(path, records, RawWriteOptions{.rate_hz = 100.0});
  std::stringstream ours, golden;
  ours << std::ifstream(path).rdbuf();
  const char* data = std::getenv("IRMOCAP_TEST_DATA");
  ASSERT_NE(data, nullptr) << "run through ctest (IRMOCAP_TEST_DATA points at tests/data)";
  std::ifstream golden_file(std::filesystem::path(data) / "golden_take.raw");
  ASSERT_TRUE(golden_file) << "tests/data/golden_take.raw is missing";
  golden << golden_file.rdbuf();
  EXPECT_EQ(ours.str(), golden.str());
  std::filesystem::remove(path);
}

TEST(Raw, CapacityFollowsTheMemoryBudget) {
  EXPECT_EQ(RawRecordCapacity(0), 0u);
  EXPECT_EQ(RawRecordCapacity(100 * sizeof(Skeleton) + 1), 100u);
}

}  // namespace
}  // namespace irmocap
