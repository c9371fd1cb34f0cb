// seqloc_node's bounded queue against a plain reference (a deque trimmed from the front),
// over seeded random sequences of pushes, pops and try_pops; and its close / wake semantics.
#include <gtest/gtest.h>

#include <deque>
#include <random>
#include <thread>

#include "ros/node_core.hpp"

namespace seqloc::ros1 {
namespace {

TEST(LatestQueue, KeepsTheNewestAndCountsTheDroppedLikeATrimmedDeque) {
  for (std::size_t capacity : {1u, 2u, 5u}) {
    for (std::uint64_t seed = 1; seed <= 20; ++seed) {
      LatestQueue<int> q(capacity);
      std::deque<int> ref;
      std::size_t ref_dropped = 0;
      std::mt19937_64 rng(seed);
      int next = 0;
      for (int step = 0; step < 500; ++step) {
        if (rng() % 3 != 0) {
          const bool dropped = q.push(next);
          ref.push_back(next++);
          const bool ref_drop = ref.size() > capacity;
          if (ref_drop) {
            ref.pop_front();
            ++ref_dropped;
          }
          EXPECT_EQ(dropped, ref_drop);
        } else if (rng() % 2 == 0) {  // the node's worker: try_pop, never waiting
          int got = -1;
          if (ref.empty()) {
            EXPECT_EQ(q.try_pop(got), LatestQueue<int>::Popped::Empty);
          } else {
            ASSERT_EQ(q.try_pop(got), LatestQueue<int>::Popped::Item);
            EXPECT_EQ(got, ref.front());
            ref.pop_front();
          }
        } else if (!ref.empty()) {
          int got = -1;
          ASSERT_EQ(q.pop(got), LatestQueue<int>::Popped::Item);
          EXPECT_EQ(got, ref.front());
          ref.pop_front();
        }
        ASSERT_EQ(q.size(), ref.size());
        EXPECT_EQ(q.dropped(), ref_dropped);
        EXPECT_LE(q.size(), capacity);
      }
      EXPECT_EQ(q.pushed(), static_cast<std::size_t>(next));
    }
  }
}

TEST(LatestQueue, CloseLetsThePopperFinishWhatIsLeftAndWakeReturnsWithoutAnItem) {
  LatestQueue<int> q(3);
  int got = 0;
  q.wake();
  EXPECT_EQ(q.pop(got), LatestQueue<int>::Popped::Woken);
  q.push(1);
  q.push(2);
  q.close();
  EXPECT_EQ(q.pop(got), LatestQueue<int>::Popped::Item);
  EXPECT_EQ(got, 1);
  EXPECT_EQ(q.pop(got), LatestQueue<int>::Popped::Item);
  EXPECT_EQ(got, 2);
  EXPECT_EQ(q.pop(got), LatestQueue<int>::Popped::Closed);
  EXPECT_EQ(q.try_pop(got), LatestQueue<int>::Popped::Closed);
  // try_pop on an open, empty queue does not wait; a closed one still gives what is left.
  LatestQueue<int> e(2);
  EXPECT_EQ(e.try_pop(got), LatestQueue<int>::Popped::Empty);
  e.push(7);
  e.close();
  EXPECT_EQ(e.try_pop(got), LatestQueue<int>::Popped::Item);
  EXPECT_EQ(got, 7);
  EXPECT_EQ(e.try_pop(got), LatestQueue<int>::Popped::Closed);
  // A popper waiting on an empty queue is released by close.
  LatestQueue<int> w(1);
  std::thread t([&] { EXPECT_EQ(w.pop(got), LatestQueue<int>::Popped::Closed); });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  w.close();
  t.join();
}

}  // namespace
}  // namespace seqloc::ros1
