// io/parallel.hpp against the plain loop: every index once, the lowest failing
// index's error whatever the timing, progress on the calling thread, at most `threads` at once.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>
#include <vector>

#include "io/parallel.hpp"

namespace seqloc {
namespace {

TEST(ParallelForIndex, RunsEveryIndexOnceAsThePlainLoop) {
  for (const std::size_t n : {0u, 1u, 7u, 1000u}) {
    for (const unsigned threads : {0u, 1u, 2u, 5u}) {
      for (const std::size_t chunk : {0u, 3u}) {
        std::vector<std::atomic<int>> hits(n);
        ParallelOptions o;
        o.threads = threads;
        o.chunk = chunk;
        parallel_for_index(n, [&](std::size_t i) { hits[i]++; }, o);
        for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(hits[i].load(), 1) << n << " " << threads << " " << i;
      }
    }
  }
}

TEST(ParallelForIndex, OneThreadRunsInOrderOnTheCaller) {
  std::vector<std::size_t> order;
  const auto caller = std::this_thread::get_id();
  bool same_thread = true;
  ParallelOptions o;
  o.threads = 1;
  parallel_for_index(
      50,
      [&](std::size_t i) {
        order.push_back(i);
        same_thread = same_thread && std::this_thread::get_id() == caller;
      },
      o);
  ASSERT_EQ(order.size(), 50u);
  for (std::size_t i = 0; i < order.size(); ++i) EXPECT_EQ(order[i], i);
  EXPECT_TRUE(same_thread);
}

TEST(ParallelForIndex, TheLowestFailingIndexIsRethrownAndEveryTaskRuns) {
  // Index 3 fails late (after a sleep), index 90 at once: the error seen is index 3's.
  for (int rep = 0; rep < 5; ++rep) {
    std::atomic<std::size_t> ran{0};
    try {
      parallel_for_index(100, [&](std::size_t i) {
        ++ran;
        if (i == 3) {
          std::this_thread::sleep_for(std::chrono::milliseconds(20));
          throw std::runtime_error("task 3");
        }
        if (i == 90 || i == 60) throw std::runtime_error("task " + std::to_string(i));
      });
      ADD_FAILURE() << "no error";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "task 3");
    }
    EXPECT_EQ(ran.load(), 100u);
  }
}

TEST(ParallelForIndex, ProgressOnTheCallerAfterEveryChunk) {
  const auto caller = std::this_thread::get_id();
  std::vector<std::pair<std::size_t, std::size_t>> calls;
  ParallelOptions o;
  o.chunk = 4;
  o.progress = [&](std::size_t done, std::size_t total) {
    EXPECT_EQ(std::this_thread::get_id(), caller);
    calls.emplace_back(done, total);
  };
  std::atomic<std::size_t> ran{0};
  parallel_for_index(10, [&](std::size_t) { ++ran; }, o);
  const std::vector<std::pair<std::size_t, std::size_t>> want{{4, 10}, {8, 10}, {10, 10}};
  EXPECT_EQ(calls, want);
  EXPECT_EQ(ran.load(), 10u);
}

TEST(ParallelForIndex, AtMostThreadsTasksAtOnce) {
  std::atomic<int> running{0}, peak{0};
  ParallelOptions o;
  o.threads = 2;
  parallel_for_index(
      40,
      [&](std::size_t) {
        const int now = ++running;
        int p = peak.load();
        while (now > p && !peak.compare_exchange_weak(p, now)) {
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
        --running;
      },
      o);
  EXPECT_LE(peak.load(), 2);
  EXPECT_GE(peak.load(), 1);
}

}  // namespace
}  // namespace seqloc
