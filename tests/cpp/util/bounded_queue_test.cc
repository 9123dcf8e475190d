#include "irmocap/util/bounded_queue.h"

#include <gtest/gtest.h>

#include <thread>

namespace irmocap {
namespace {

using namespace std::chrono_literals;

TEST(BoundedQueue, DropOldestKeepsTheNewestAndCounts) {
  BoundedQueue<int> queue(3, QueueFullPolicy::kDropOldest);
  for (int i = 0; i < 5; ++i) queue.Push(i);
  EXPECT_EQ(queue.Dropped(), 2u);
  EXPECT_EQ(*queue.Pop(0ns), 2);
  EXPECT_EQ(*queue.Pop(0ns), 3);
  EXPECT_EQ(*queue.Pop(0ns), 4);
  EXPECT_FALSE(queue.Pop(1ms).has_value());
}

TEST(BoundedQueue, DropNewestRejectsThePush) {
  BoundedQueue<int> queue(2, QueueFullPolicy::kDropNewest);
  EXPECT_TRUE(queue.Push(1));
  EXPECT_TRUE(queue.Push(2));
  EXPECT_FALSE(queue.Push(3));
  EXPECT_EQ(queue.Dropped(), 1u);
  EXPECT_EQ(*queue.Pop(0ns), 1);
}

TEST(BoundedQueue, BlockWaitsForTheConsumerAndLosesNothing) {
  BoundedQueue<int> queue(2, QueueFullPolicy::kBlock);
  std::thread producer([&] {
    for (int i = 0; i < 100; ++i) queue.Push(i);
    queue.Close();
  });
  int expected = 0;
  while (auto item = queue.Pop(1s)) EXPECT_EQ(*item, expected++);
  producer.join();
  EXPECT_EQ(expected, 100);
  EXPECT_EQ(queue.Dropped(), 0u);
  EXPECT_TRUE(queue.IsClosedAndEmpty());
}

TEST(BoundedQueue, CloseWakesABlockedProducer) {
  BoundedQueue<int> queue(1, QueueFullPolicy::kBlock);
  queue.Push(1);
  std::thread producer([&] { EXPECT_FALSE(queue.Push(2)); });
  std::this_thread::sleep_for(10ms);
  queue.Close();
  producer.join();
}

TEST(BoundedQueue, RejectsZeroCapacity) {
  EXPECT_THROW(BoundedQueue<int>(0, QueueFullPolicy::kBlock), std::invalid_argument);
}

}  // namespace
}  // namespace irmocap
