#pragma once
// The parts of seqloc_node that are not ROS plumbing: the bounded image queue (newest kept,
// oldest dropped and counted) and the Match message of a Localizer answer.
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <mutex>
#include <string>

#include <seqloc_msgs/Match.h>

#include "engine/localizer.hpp"
#include "maps/map.hpp"

namespace seqloc::ros1 {

// A queue of at most `capacity` items between the subscriber (push) and the Localizer's
// thread (pop). When it is full, push drops the oldest item, so the node answers the newest
// images and never queues without bound; dropped() counts them.
template <class T>
class LatestQueue {
 public:
  explicit LatestQueue(std::size_t capacity) : capacity_(capacity < 1 ? 1 : capacity) {}

  // Returns true when an older item was dropped to make room.
  bool push(T item) {
    bool dropped = false;
    {
      std::lock_guard<std::mutex> lock(m_);
      if (q_.size() >= capacity_) {
        q_.pop_front();
        ++dropped_;
        dropped = true;
      }
      q_.push_back(std::move(item));
      ++pushed_;
    }
    cv_.notify_one();
    return dropped;
  }
  enum class Popped { Item, Woken, Closed, Empty };
  // Waits for an item (Item), a wake() (Woken: no item), or the end (Closed: closed and
  // empty).
  Popped pop(T& out) {
    std::unique_lock<std::mutex> lock(m_);
    cv_.wait(lock, [&] { return !q_.empty() || closed_ || woken_; });
    if (woken_) {
      woken_ = false;
      return Popped::Woken;
    }
    if (q_.empty()) return Popped::Closed;
    out = std::move(q_.front());
    q_.pop_front();
    return Popped::Item;
  }
  // The oldest item without waiting (Item), Empty when there is none, Closed when closed and
  // empty. (A wake() is left for pop().)
  Popped try_pop(T& out) {
    std::lock_guard<std::mutex> lock(m_);
    if (q_.empty()) return closed_ ? Popped::Closed : Popped::Empty;
    out = std::move(q_.front());
    q_.pop_front();
    return Popped::Item;
  }
  // Makes the next (or a waiting) pop() return Woken, without an item.
  void wake() {
    {
      std::lock_guard<std::mutex> lock(m_);
      woken_ = true;
    }
    cv_.notify_all();
  }
  // No more pushes; pop() gives what is left, then false.
  void close() {
    {
      std::lock_guard<std::mutex> lock(m_);
      closed_ = true;
    }
    cv_.notify_all();
  }
  std::size_t capacity() const { return capacity_; }
  std::size_t dropped() const {
    std::lock_guard<std::mutex> lock(m_);
    return dropped_;
  }
  std::size_t pushed() const {
    std::lock_guard<std::mutex> lock(m_);
    return pushed_;
  }
  std::size_t size() const {
    std::lock_guard<std::mutex> lock(m_);
    return q_.size();
  }

 private:
  const std::size_t capacity_;
  mutable std::mutex m_;
  std::condition_variable cv_;
  std::deque<T> q_;
  std::size_t dropped_ = 0, pushed_ = 0;
  bool closed_ = false, woken_ = false;
};

// The Match of answer `r` to query `query` of stream `stream` (header stamp and frame_id are
// the caller's): the results CSV row's fields, plus the map frame's position when it has one.
seqloc_msgs::Match match_message(const LocalizeResult& r, const Map& map, std::uint64_t query,
                                 std::uint32_t stream, double localize_seconds);
// An image that could not be read or described: hidden, NaN cost and confidence.
seqloc_msgs::Match failed_match_message(std::uint64_t query, std::uint32_t stream);

}  // namespace seqloc::ros1
