#pragma once
// A small Redis Cluster client on Debian's hiredis (which speaks to one server and knows
// nothing of clusters): the key -> hash slot -> master routing of the cluster spec (CRC16
// of the key or its {hash tag}, mod 16384), the slot map from CLUSTER SLOTS, MOVED and ASK
// redirects, and reconnecting after a node fails and its replica takes over. Commands go
// out as one pipeline per node, written to every node before any reply is read, so a batch
// costs one round trip per node however many keys it has.
//
// Fail-over: a command whose node is unreachable, or that a node answers CLUSTERDOWN /
// TRYAGAIN / LOADING, is sent again after re-reading the slot map from any reachable node,
// with a short back-off, until `retry_ms` have passed since the batch started; then the
// batch throws ClusterUnavailable (nothing partial is returned). A batch either gets every
// reply or throws.
//
// Not thread-safe: one Cluster per thread (each holds one connection per node).
#include <array>
#include <deque>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "io/error.hpp"

struct redisContext;

namespace seqloc::redis {

// The cluster could not answer within the retry budget (every node down, fail-over not
// finished, unreachable seeds).
class ClusterUnavailable : public Error {
 public:
  using Error::Error;
};

struct Reply {
  enum class Type { Nil, String, Integer, Status, Error, Array };
  Type type = Type::Nil;
  std::string str;  // String, Status, Error
  long long integer = 0;
  std::vector<Reply> elements;
  bool is_error() const { return type == Type::Error; }
};

struct ClusterOptions {
  std::vector<std::string> seeds;  // "HOST:PORT", any nodes of the cluster
  int timeout_ms = 2000;           // connect and per-read timeout
  int retry_ms = 10000;            // how long a batch keeps retrying before it throws
};

struct ClusterStats {
  std::size_t batches = 0, commands = 0;
  std::size_t moved = 0, ask = 0;           // redirects followed
  std::size_t reconnects = 0;               // connections opened (the first ones too)
  std::size_t retried_batches = 0;          // batches that needed a second round
  std::size_t slot_refreshes = 0;           // CLUSTER SLOTS read again
};

// "HOST:PORT" -> host and port; throws naming `what` on anything else.
void parse_host_port(const std::string& text, std::string& host, int& port, const std::string& what);
// "HOST:PORT,HOST:PORT" (or '+' between) -> the list; throws on an empty or bad entry.
std::vector<std::string> parse_node_list(const std::string& text, const std::string& what);

class Cluster {
 public:
  // Connects to the first reachable seed and reads the slot map. Throws ClusterUnavailable
  // naming every seed when none answers, seqloc::Error when a node is not in cluster mode
  // or the slots are not all served.
  explicit Cluster(ClusterOptions options);
  ~Cluster();
  Cluster(const Cluster&) = delete;
  Cluster& operator=(const Cluster&) = delete;

  // Every command's reply, in order. A command is its arguments; the routing key is the
  // second (GET key, SETRANGE key ...). Error replies other than redirects and the
  // transient ones above are returned as Reply::Type::Error.
  std::vector<Reply> run(const std::vector<std::vector<std::string>>& commands);
  Reply run(const std::vector<std::string>& command) {
    return run(std::vector<std::vector<std::string>>{command}).at(0);
  }
  // One command sent to every master (FLUSHALL, WAIT, INFO ...): one reply per master, in
  // masters() order.
  std::vector<Reply> run_on_masters(const std::vector<std::string>& command);

  // The masters serving slots now, as "HOST:PORT", in slot order.
  std::vector<std::string> masters() const;
  const ClusterStats& stats() const { return stats_; }
  std::string describe() const;  // "redis cluster 127.0.0.1:7000,..." for messages

  static std::uint16_t crc16(std::string_view data);
  // The key's hash slot: CRC16 of the key, or of its {hash tag} when it has a non-empty one.
  static std::uint16_t slot_of(std::string_view key);

 private:
  struct Node {
    std::string host;
    int port = 0;
    redisContext* ctx = nullptr;
    std::string addr() const { return host + ":" + std::to_string(port); }
  };
  int node_index(const std::string& host, int port);
  bool connect(Node& n, std::string& problem);
  void drop(Node& n);
  // Reads CLUSTER SLOTS from any reachable node; false (and `problem`) when none answered.
  bool refresh_slots(std::string& problem);

  ClusterOptions options_;
  std::deque<Node> nodes_;  // a deque: Node references stay valid as it grows
  std::array<int, 16384> slot_node_{};  // node index per slot, -1 when unserved
  ClusterStats stats_;
};

}  // namespace seqloc::redis
