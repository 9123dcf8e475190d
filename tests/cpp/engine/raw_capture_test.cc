// The RAW capture module: records collected per frame up to the requested count, written on its
// own thread, the memory budget's capacity, and a failed write that keeps the records.
#include <gtest/gtest.h>

#include <filesystem>

#include "irmocap/engine/raw_capture.h"
#include "irmocap/util/check.h"
#include "../test_temp.h"

namespace irmocap {
namespace {

std::filesystem::path TempDir() {
  return FreshTestFolder("raw_capture");
}

FrameContext FrameWithSkeleton(uint64_t index) {
  FrameContext frame;
  frame.index = index;
  frame.has_skeleton = true;
  for (size_t j = 0; j < kNumJoints; ++j)
    frame.skeleton.skeleton.Set(static_cast<Joint>(j), Vec3d(static_cast<double>(index), static_cast<double>(j), 1.5));
  return frame;
}

TEST(RawCapture, CollectsTheRequestedRecordsAndWritesThemOffThePipelineThread) {
  const auto dir = TempDir();
  RawCaptureModule capture;
  EXPECT_EQ(capture.Capacity(), RawRecordCapacity(RawCaptureModule::kDefaultBudgetBytes));
  capture.Start(dir / "take.raw", 5);
  EXPECT_EQ(capture.Status().state, CaptureState::kCapturing);
  FrameContext no_skeleton;
  no_skeleton.has_skeleton = false;
  capture.Process(no_skeleton);  // frames without a skeleton are not records
  for (uint64_t f = 0; f < 8; ++f) {
    FrameContext frame = FrameWithSkeleton(f);
    capture.Process(frame);  // the last three arrive while (or after) it is written: ignored
  }
  ASSERT_TRUE(capture.WaitUntilDone(10.0));
  const CaptureStatus status = capture.Status();
  EXPECT_EQ(status.state, CaptureState::kWritten) << status.error;
  EXPECT_EQ(status.captured, 5u);
  const std::vector<Skeleton> records = ReadRaw(dir / "take.raw");
  ASSERT_EQ(records.size(), 5u);
  for (size_t r = 0; r < 5; ++r) EXPECT_EQ(records[r].Get(Joint::kLWrist)->x, static_cast<double>(r));
  std::filesystem::remove_all(dir);
}

TEST(RawCapture, RefusesWhatItCannotDoWithAReason) {
  const auto dir = TempDir();
  RawCaptureModule small(64 * 1024);
  EXPECT_GT(small.Capacity(), 10u);
  EXPECT_THROW(small.Start(dir / "a.raw", small.Capacity() + 1), std::invalid_argument);
  EXPECT_THROW(small.Start(dir / "a.raw", 0), std::invalid_argument);
  std::filesystem::create_directories(dir / "exists.raw");
  EXPECT_THROW(small.Start(dir / "exists.raw", 3), FileError);  // checked before capturing
  small.Start(dir / "a.raw", 3);
  EXPECT_THROW(small.Start(dir / "b.raw", 3), std::invalid_argument);  // one capture at a time
  EXPECT_THROW(RawCaptureModule(16), std::invalid_argument);
  std::filesystem::remove_all(dir);
}

TEST(RawCapture, AFailedWriteKeepsTheRecordsForAnotherPath) {
  const auto dir = TempDir();
  RawCaptureModule capture;
  capture.Start(dir / "missing_folder" / "take.raw", 4);
  for (uint64_t f = 0; f < 4; ++f) {
    FrameContext frame = FrameWithSkeleton(f);
    capture.Process(frame);
  }
  ASSERT_TRUE(capture.WaitUntilDone(10.0));
  CaptureStatus status = capture.Status();
  ASSERT_EQ(status.state, CaptureState::kFailed);
  EXPECT_NE(status.error.find("missing_folder"), std::string::npos) << status.error;
  EXPECT_NE(status.error.find("kept in memory"), std::string::npos) << status.error;
  capture.WriteTo(dir / "take.raw");
  ASSERT_TRUE(capture.WaitUntilDone(10.0));
  EXPECT_EQ(capture.Status().state, CaptureState::kWritten);
  EXPECT_EQ(ReadRaw(dir / "take.raw").size(), 4u);
  std::filesystem::remove_all(dir);
}

TEST(RawCapture, StopWritesWhatWasCollected) {
  const auto dir = TempDir();
  RawCaptureModule capture;
  capture.Start(dir / "take.raw", 100);
  for (uint64_t f = 0; f < 7; ++f) {
    FrameContext frame = FrameWithSkeleton(f);
    capture.Process(frame);
  }
  capture.Stop();
  ASSERT_TRUE(capture.WaitUntilDone(10.0));
  EXPECT_EQ(ReadRaw(dir / "take.raw").size(), 7u);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace irmocap
