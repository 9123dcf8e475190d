#include "irmocap/util/object_pool.h"

#include <gtest/gtest.h>

#include <thread>

namespace irmocap {
namespace {

using namespace std::chrono_literals;

TEST(ObjectPool, ReusesObjectsOnceReleasedAndCountsUnderruns) {
  ObjectPool<int> pool(2, [] { return std::make_shared<int>(0); });
  auto a = pool.TryAcquire();
  auto b = pool.TryAcquire();
  ASSERT_TRUE(a && b);
  EXPECT_NE(a.get(), b.get());
  EXPECT_EQ(pool.TryAcquire(), nullptr);
  EXPECT_EQ(pool.Underruns(), 1u);
  int* address = a.get();
  a.reset();
  auto c = pool.TryAcquire();
  EXPECT_EQ(c.get(), address);
}

TEST(ObjectPool, AcquireWaitsForARelease) {
  ObjectPool<int> pool(1, [] { return std::make_shared<int>(0); });
  auto a = pool.TryAcquire();
  std::thread releaser([&] {
    std::this_thread::sleep_for(5ms);
    a.reset();
  });
  auto b = pool.Acquire(2s);
  releaser.join();
  EXPECT_NE(b, nullptr);
  EXPECT_EQ(pool.Acquire(1ms), nullptr);
}

}  // namespace
}  // namespace irmocap
